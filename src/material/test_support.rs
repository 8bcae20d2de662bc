//! Test-only statistics shared by the material and light tests: a small deterministic PRNG, the
//! chi-square goodness-of-fit test (Mitsuba/pbrt-v4 style) and a partition of the sphere of
//! directions adapted to peaked lobes, with quadrature of densities over its cells.

use crate::geometry::Frame;
use glam::{DVec3, Vec2, Vec3};

/// SplitMix64 (Steele, Lea & Flood 2014): tiny, fixed-seed, statistically adequate for tests, and
/// independent of the sampling module (which is rewritten elsewhere).
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// Generator with the given seed.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform f32 in [0, 1) (24 random bits).
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// Uniform f64 in [0, 1) (53 random bits).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform point in [0, 1)².
    pub fn next_vec2(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

/// ln Γ(x) for x > 0 (Lanczos approximation, g = 7, n = 9; ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    #[allow(clippy::excessive_precision)] // the published coefficients, verbatim
    const C: [f64; 9] = [
        0.999_999_999_999_809_93,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_13,
        -176.615_029_162_140_59,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_571_6e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection formula.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma Q(a, x) = Γ(a, x)/Γ(a): series for x < a + 1, Lentz's
/// continued fraction otherwise.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let prefix = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * prefix
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        prefix * h
    }
}

/// Outcome of a chi-square test.
#[derive(Debug)]
pub struct ChiSquare {
    /// Test statistic.
    pub statistic: f64,
    /// Degrees of freedom after pooling.
    pub dof: usize,
    /// P-value (probability of a statistic at least this large under the null hypothesis).
    pub p_value: f64,
}

/// Pearson's chi-square test of observed against expected counts. Cells expected below 5 are
/// pooled (smallest first) until the pool reaches 5, as in Mitsuba's `chi2` test; samples in a
/// final pool with essentially zero expectation are an immediate failure (`p_value = 0`). Cells
/// whose quadrature found zero are pooled rather than failed outright, because a cell cut by the
/// horizon can hold a sliver of positive density the quadrature points miss.
pub fn chi_square(observed: &[f64], expected: &[f64]) -> ChiSquare {
    let impossible = ChiSquare {
        statistic: f64::INFINITY,
        dof: 0,
        p_value: 0.0,
    };
    let mut order: Vec<usize> = (0..expected.len()).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let (mut statistic, mut cells) = (0.0, 0usize);
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    for &i in &order {
        if expected[i] < 5.0 || pool_e > 0.0 && pool_e < 5.0 {
            pool_o += observed[i];
            pool_e += expected[i];
            if pool_e >= 5.0 {
                statistic += (pool_o - pool_e).powi(2) / pool_e;
                cells += 1;
                pool_o = 0.0;
                pool_e = 0.0;
            }
            continue;
        }
        statistic += (observed[i] - expected[i]).powi(2) / expected[i];
        cells += 1;
    }
    if pool_e > 0.0 || pool_o > 0.0 {
        if pool_e < 1e-6 {
            if pool_o > 0.0 {
                return impossible;
            }
        } else {
            statistic += (pool_o - pool_e).powi(2) / pool_e;
            cells += 1;
        }
    }
    let dof = cells.saturating_sub(1).max(1);
    ChiSquare {
        statistic,
        dof,
        p_value: gamma_q(dof as f64 / 2.0, statistic / 2.0),
    }
}

/// Per-test significance so that `tests` independent tests together keep `alpha` (Šidák).
pub fn sidak_significance(alpha: f64, tests: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / tests as f64)
}

/// A partition of the sphere of directions into cells of (z', φ') in a frame around `axis`, where
/// z' = cos of the angle to the axis. Bands in z' are uniform on [−1, 0) and, on [0, 1], equally
/// probable under a `cos^n` lobe around the axis (z' = (k/K)^(1/(n+1))): cells shrink where a
/// Phong lobe of exponent `n` (or a cosine lobe, n = 1) concentrates, so peaked lobes are
/// resolved. Any partition is a valid chi-square test; this one merely keeps it sensitive.
pub struct SpherePartition {
    /// Orthonormal (s, t, n) in f64: for Ns = 1e4 the bands near the axis are ~4e-6 wide in z',
    /// so an f32 frame (error ~6e-8) would misfile a percent of the samples near band edges.
    frame: [DVec3; 3],
    z_edges: Vec<f64>,
    phi_bins: usize,
    exponent: f64,
}

impl SpherePartition {
    /// Partition around unit `axis` adapted to exponent `n`, with `back` bands below the
    /// equator, `front` above and `phi_bins` in azimuth.
    pub fn new(axis: Vec3, n: f32, back: usize, front: usize, phi_bins: usize) -> Self {
        let exponent = n as f64;
        let mut z_edges: Vec<f64> = (0..back).map(|k| -1.0 + k as f64 / back as f64).collect();
        z_edges.extend((0..=front).map(|k| (k as f64 / front as f64).powf(1.0 / (exponent + 1.0))));
        z_edges[back] = 0.0;
        let f = Frame::from_normal(axis);
        let n = axis.as_dvec3().normalize();
        let s = (f.s.as_dvec3() - n * n.dot(f.s.as_dvec3())).normalize();
        SpherePartition {
            frame: [s, n.cross(s), n],
            z_edges,
            phi_bins,
            exponent,
        }
    }

    /// Azimuths φ' ∈ [0, 2π) where the circle of directions (r cos φ', r sin φ', z') crosses the
    /// shading plane (world z = 0), across which the BSDF densities jump: the quadrature splits
    /// there instead of smearing the jump over a sub-interval.
    fn horizon_crossings(&self, r: f64, z: f64) -> Vec<f64> {
        let [s, t, n] = self.frame;
        let (a, b, c) = (r * s.z, r * t.z, z * n.z);
        let amplitude = (a * a + b * b).sqrt();
        if amplitude <= 0.0 || (c / amplitude).abs() >= 1.0 {
            return Vec::new();
        }
        let phase = b.atan2(a);
        let half = (-c / amplitude).acos();
        let two_pi = 2.0 * std::f64::consts::PI;
        vec![
            (phase + half).rem_euclid(two_pi),
            (phase - half).rem_euclid(two_pi),
        ]
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        (self.z_edges.len() - 1) * self.phi_bins
    }

    /// Cell of unit direction `w`.
    pub fn cell(&self, w: Vec3) -> usize {
        // Renormalised: an f32 length error of 6e-8 is 1.4 % of the narrowest band at Ns = 1e4.
        let w = w.as_dvec3().normalize();
        let [s, t, n] = self.frame;
        let l = DVec3::new(w.dot(s), w.dot(t), w.dot(n));
        let z = l.z.clamp(-1.0, 1.0);
        let bands = self.z_edges.len() - 1;
        let band = self.z_edges[1..]
            .partition_point(|&e| e <= z)
            .min(bands - 1);
        let phi = l.y.atan2(l.x).rem_euclid(2.0 * std::f64::consts::PI);
        let p = ((phi / (2.0 * std::f64::consts::PI)) * self.phi_bins as f64) as usize;
        band * self.phi_bins + p.min(self.phi_bins - 1)
    }

    /// ∫ density dω over every cell: Gauss–Legendre in z' on sub-intervals whose breakpoints are
    /// the union of a uniform split in z', a split uniform in the lobe's cumulative variable
    /// c = z'^(n+1), and a geometric split of c toward 0 (where z' = c^(1/(n+1)) sweeps most of the
    /// hemisphere), so smooth and peaked densities are both resolved; midpoint rule with `sub`
    /// steps per cell in φ', split where the circle crosses the shading plane.
    pub fn integrate(&self, density: impl Fn(Vec3) -> f64, sub: usize) -> Vec<f64> {
        let bands = self.z_edges.len() - 1;
        let mut out = vec![0.0; self.len()];
        let two_pi = 2.0 * std::f64::consts::PI;
        let dphi = two_pi / (self.phi_bins * sub) as f64;
        let m = self.exponent + 1.0;
        for band in 0..bands {
            let (z0, z1) = (self.z_edges[band], self.z_edges[band + 1]);
            let mut breaks: Vec<f64> = (0..=sub)
                .map(|k| z0 + (z1 - z0) * k as f64 / sub as f64)
                .collect();
            if z0 >= 0.0 {
                let (c0, c1) = (z0.powf(m), z1.powf(m));
                let mut cs: Vec<f64> = (1..sub)
                    .map(|k| c0 + (c1 - c0) * k as f64 / sub as f64)
                    .collect();
                let mut c = c0 + (c1 - c0) / sub as f64;
                for _ in 0..80 {
                    c *= 0.5;
                    if c <= c0 {
                        break;
                    }
                    cs.push(c);
                }
                breaks.extend(cs.into_iter().map(|c| c.powf(1.0 / m)));
            }
            breaks.sort_by(f64::total_cmp);
            for pair in breaks.windows(2) {
                let dz = pair[1] - pair[0];
                if dz <= 0.0 {
                    continue;
                }
                // Three-point Gauss–Legendre: exact to degree 5, and no node on a band edge,
                // where densities may jump (the Phong lobe's α = 90° cut lies on z' = 0).
                let (mid, half) = (0.5 * (pair[0] + pair[1]), 0.5 * dz);
                let x = (0.6f64).sqrt();
                let nodes = [
                    (mid - x * half, 5.0 / 18.0),
                    (mid, 8.0 / 18.0),
                    (mid + x * half, 5.0 / 18.0),
                ];
                for (z, w) in nodes {
                    let r = (1.0 - z * z).max(0.0).sqrt();
                    let crossings = self.horizon_crossings(r, z);
                    for cell in 0..self.phi_bins {
                        let (a, b) = (
                            cell as f64 * dphi * sub as f64,
                            (cell + 1) as f64 * dphi * sub as f64,
                        );
                        let mut phis: Vec<f64> = (0..=sub).map(|k| a + k as f64 * dphi).collect();
                        phis.extend(crossings.iter().copied().filter(|&c| c > a && c < b));
                        phis.sort_by(f64::total_cmp);
                        let mut sum = 0.0;
                        for q in phis.windows(2) {
                            let phi = 0.5 * (q[0] + q[1]);
                            let [fs, ft, fn_] = self.frame;
                            let dir = fs * (r * phi.cos()) + ft * (r * phi.sin()) + fn_ * z;
                            sum += density(dir.as_vec3()) * (q[1] - q[0]);
                        }
                        out[band * self.phi_bins + cell] += sum * w * dz;
                    }
                }
            }
        }
        out
    }
}

/// Mean and standard error of the mean.
pub fn mean_and_standard_error(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut n, mut sum, mut sum2) = (0.0, 0.0, 0.0);
    for v in values {
        n += 1.0;
        sum += v;
        sum2 += v * v;
    }
    let mean = sum / n;
    let variance = (sum2 / n - mean * mean).max(0.0) * n / (n - 1.0);
    (mean, (variance / n).sqrt())
}

#[test]
fn chi_square_p_values_match_known_quantiles() {
    // χ²(0.999; k) quantiles from tables: k = 1: 10.828, k = 10: 29.588, k = 100: 149.449.
    for (k, q) in [(1.0, 10.828), (10.0, 29.588), (100.0, 149.449)] {
        let p = gamma_q(k / 2.0, q / 2.0);
        assert!((p - 1e-3).abs() < 2e-5, "k={k}: {p}");
    }
    assert!((gamma_q(1.0, 1.0) - (-1.0f64).exp()).abs() < 1e-12);
}
