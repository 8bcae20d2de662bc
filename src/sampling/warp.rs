//! Warps from the unit square to the domains the integrators sample, each with its density.
//!
//! Naming follows the measure: `square_to_X` maps u ∈ [0,1)² to X, `square_to_X_pdf` is the density
//! of the result with respect to X's natural measure (solid angle for directions, area for points).

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_4, PI};

/// Uniform point on the unit disk (Shirley–Chiu concentric map: keeps strata compact, which matters
/// for quasi-Monte Carlo points). With o = 2u − 1 and the larger of |o.x|, |o.y| as the radius r,
/// the point is r (cos θ, sin θ) at θ = (π/4)(o.y/o.x), or at θ = π/2 − (π/4)(o.x/o.y), i.e.
/// (sin φ, cos φ) at φ = (π/4)(o.x/o.y): both through [`sin_cos_quarter_pi`].
#[inline]
pub fn square_to_uniform_disk_concentric(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    if o.x.abs() > o.y.abs() {
        let (sin, cos) = sin_cos_quarter_pi(o.y / o.x);
        Vec2::new(o.x * cos, o.x * sin)
    } else {
        let (sin, cos) = sin_cos_quarter_pi(o.x / o.y);
        Vec2::new(o.y * sin, o.y * cos)
    }
}

/// (sin(πt/4), cos(πt/4)) for |t| ≤ 1, by polynomials in t² fitted (near-minimax over [−1, 1])
/// for this range: at most 1.7 ulp from the exact values for sin and 1.3 ulp for cos over about
/// 2·10⁶ points of [−1, 1] (the test below holds both under 2 ulp), where
/// `((PI / 4.0) * t).sin()` is 1.9 ulp off through the rounding of its argument. Inlined, they
/// spare the path tracer an out-of-line libm `sincosf` per diffuse bounce (2.4–2.7 % of perf's
/// samples, Cornell box).
#[inline]
pub fn sin_cos_quarter_pi(t: f32) -> (f32, f32) {
    let z = t * t;
    // The fit's leading coefficient rounds to π/4 in f32.
    let sin = t * (FRAC_PI_4 + z * (-0.080_745_436 + z * (0.002_490_007 + z * -3.595_451e-5)));
    let cos = 1.0
        + z * (-0.308_425_13 + z * (0.015_854_325 + z * (-0.000_325_938_63 + z * 3.529_811_2e-6)));
    (sin, cos)
}

/// Cosine-weighted direction on the +z hemisphere (Malley: lift the concentric disk).
/// Density `cos θ / π` per solid angle.
#[inline]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = square_to_uniform_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Density of [`square_to_cosine_hemisphere`]: `max(cos θ, 0) / π`.
#[inline]
pub fn square_to_cosine_hemisphere_pdf(w: Vec3) -> f32 {
    w.z.max(0.0) * FRAC_1_PI
}

/// Uniform direction on the +z hemisphere. Density `1 / 2π`.
pub fn square_to_uniform_hemisphere(u: Vec2) -> Vec3 {
    let z = u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`square_to_uniform_hemisphere`].
pub fn square_to_uniform_hemisphere_pdf(w: Vec3) -> f32 {
    if w.z >= 0.0 {
        0.5 * FRAC_1_PI
    } else {
        0.0
    }
}

/// Uniform direction on the unit sphere. Density `1 / 4π`.
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Direction in a cone of directions around +z with `cos θ ≥ cos_max`, uniform in solid angle.
/// Density `1 / (2π (1 − cos_max))`.
pub fn square_to_uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let z = 1.0 - u.x * (1.0 - cos_max);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Barycentric coordinates (b0, b1) of a uniform point on a triangle (the third is 1 − b0 − b1).
/// Uses the square-root parameterisation, which keeps low-discrepancy structure reasonably well.
#[inline]
pub fn square_to_uniform_triangle(u: Vec2) -> Vec2 {
    let su = u.x.sqrt();
    Vec2::new(1.0 - su, u.y * su)
}

/// 1/Φ with Φ = (1 + √5)/2, the golden ratio: `{i/Φ} = {i·Φ}` spaces azimuths most evenly.
const INVERSE_GOLDEN_RATIO: f64 = 0.618_033_988_749_894_8;

/// Azimuth `2π·{i/Φ + rotation}` of spherical Fibonacci point i, in f64 so large i keep precision.
fn fibonacci_azimuth(i: u32, rotation: f32) -> f32 {
    (2.0 * std::f64::consts::PI * (i as f64 * INVERSE_GOLDEN_RATIO + rotation as f64).fract())
        as f32
}

/// Direction with cosine `z` and azimuth `phi`.
fn direction_from_cos_theta(z: f32, phi: f32) -> Vec3 {
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Point i (taken mod n) of the spherical Fibonacci set of n points on the unit sphere
/// (Marques et al., "Spherical Fibonacci Point Sets for Illumination Integrals", CGF 2013):
/// `z_i = 1 − (2i + 1)/n`, `φ_i = 2π·{i/Φ + rotation}`. `rotation` ∈ [0, 1) turns the set about z
/// (a random rotation randomises it). Each point stands for solid angle 4π/n. n = 0 counts as 1.
pub fn spherical_fibonacci_sphere(i: u32, n: u32, rotation: f32) -> Vec3 {
    let n = n.max(1);
    let i = i % n;
    let z = (1.0 - (2.0 * i as f64 + 1.0) / n as f64) as f32;
    direction_from_cos_theta(z, fibonacci_azimuth(i, rotation))
}

/// Point i (mod n) of the spherical Fibonacci set on the +z hemisphere, uniform in solid angle:
/// `z_i = 1 − (i + ½)/n` (the midpoint rule in z = cos θ, whose density is uniform), same φ_i.
pub fn spherical_fibonacci_uniform_hemisphere(i: u32, n: u32, rotation: f32) -> Vec3 {
    let n = n.max(1);
    let i = i % n;
    let z = (1.0 - (i as f64 + 0.5) / n as f64) as f32;
    direction_from_cos_theta(z, fibonacci_azimuth(i, rotation))
}

/// Point i (mod n) of the cosine-weighted spherical Fibonacci set on the +z hemisphere:
/// `z_i = sqrt(1 − (i + ½)/n)`, same φ_i. Malley's method lifted to the hemisphere: z = cos θ has
/// density 2z, i.e. z² is uniform, so the midpoint rule is applied to z². Each point carries
/// weight 1/n for the density `cos θ / π` ([`square_to_cosine_hemisphere_pdf`]).
pub fn spherical_fibonacci_cosine_hemisphere(i: u32, n: u32, rotation: f32) -> Vec3 {
    let n = n.max(1);
    let i = i % n;
    let z = (1.0 - (i as f64 + 0.5) / n as f64).sqrt() as f32;
    direction_from_cos_theta(z, fibonacci_azimuth(i, rotation))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Midpoint-rule integral of a density over the square's image, by a fine grid on u.
    fn grid(n: usize) -> impl Iterator<Item = Vec2> {
        (0..n * n).map(move |i| {
            Vec2::new(
                ((i % n) as f32 + 0.5) / n as f32,
                ((i / n) as f32 + 0.5) / n as f32,
            )
        })
    }

    /// |v − exact| in units of the spacing of f32 at the exact value.
    fn ulps(v: f32, exact: f64) -> f64 {
        let spacing = {
            let e = exact.abs() as f32;
            (f32::from_bits(e.to_bits() + 1) - e) as f64
        };
        (v as f64 - exact).abs() / spacing
    }

    #[test]
    fn sin_cos_quarter_pi_is_within_two_ulps() {
        let n = 1 << 21;
        let (mut worst_sin, mut worst_cos) = (0.0f64, 0.0f64);
        for i in 0..=n {
            let t = (2.0 * i as f64 / n as f64 - 1.0) as f32;
            let (sin, cos) = sin_cos_quarter_pi(t);
            let angle = std::f64::consts::FRAC_PI_4 * t as f64;
            if t != 0.0 {
                worst_sin = worst_sin.max(ulps(sin, angle.sin()));
            }
            worst_cos = worst_cos.max(ulps(cos, angle.cos()));
        }
        assert!(
            worst_sin < 2.0 && worst_cos < 2.0,
            "{worst_sin} {worst_cos}"
        );
        assert_eq!(sin_cos_quarter_pi(0.0), (0.0, 1.0));
        // Tiny arguments: sin stays relative-accurate.
        let (tiny, _) = sin_cos_quarter_pi(1e-30);
        assert!(ulps(tiny, std::f64::consts::FRAC_PI_4 * 1e-30f32 as f64) < 2.0);
    }

    #[test]
    fn concentric_disk_matches_its_definition() {
        // r (cos θ, sin θ) with the angles of the map's definition, in f64.
        for u in grid(64) {
            let o = 2.0 * u.as_dvec2() - glam::DVec2::ONE;
            let (r, theta) = if o.x.abs() > o.y.abs() {
                (o.x, std::f64::consts::FRAC_PI_4 * (o.y / o.x))
            } else {
                (
                    o.y,
                    std::f64::consts::FRAC_PI_2 - std::f64::consts::FRAC_PI_4 * (o.x / o.y),
                )
            };
            let d = square_to_uniform_disk_concentric(u).as_dvec2();
            assert!(
                (d - r * glam::DVec2::new(theta.cos(), theta.sin()))
                    .abs()
                    .max_element()
                    < 4e-7
            );
        }
        assert_eq!(
            square_to_uniform_disk_concentric(Vec2::splat(0.5)),
            Vec2::ZERO
        );
    }

    #[test]
    fn cosine_hemisphere_has_right_moments() {
        // E[cos θ] = 2/3 and E[cos² θ] = 1/2 under density cos θ / π.
        let n = 256;
        let (m1, m2) =
            grid(n)
                .map(square_to_cosine_hemisphere)
                .fold((0.0f64, 0.0f64), |(a, b), w| {
                    assert!((w.length() - 1.0).abs() < 1e-4 && w.z >= 0.0);
                    (a + w.z as f64, b + (w.z * w.z) as f64)
                });
        let count = (n * n) as f64;
        assert!((m1 / count - 2.0 / 3.0).abs() < 1e-3);
        assert!((m2 / count - 0.5).abs() < 1e-3);
    }

    #[test]
    fn uniform_sphere_and_hemisphere_are_centred() {
        let n = 128;
        let mean: Vec3 = grid(n).map(square_to_uniform_sphere).sum::<Vec3>() / (n * n) as f32;
        assert!(mean.length() < 1e-3);
        let mz: f32 = grid(n)
            .map(|u| square_to_uniform_hemisphere(u).z)
            .sum::<f32>()
            / (n * n) as f32;
        assert!((mz - 0.5).abs() < 1e-3);
    }

    #[test]
    fn triangle_barycentrics_are_uniform() {
        let n = 128;
        let mean: Vec2 = grid(n).map(square_to_uniform_triangle).sum::<Vec2>() / (n * n) as f32;
        assert!((mean - Vec2::splat(1.0 / 3.0)).length() < 1e-3);
    }

    #[test]
    fn spherical_fibonacci_cosine_hemisphere_has_right_moments() {
        // Under cos θ/π: E[z] = 2/3, E[z²] = 1/2 (exact here: z² is the midpoint rule of a
        // linear function), E[x] = E[y] = 0. Deterministic set: errors are O(1/n), so 1e-3 at n = 4096.
        for rotation in [0.0, 0.37] {
            let n = 4096;
            let w: Vec<Vec3> = (0..n)
                .map(|i| spherical_fibonacci_cosine_hemisphere(i, n, rotation))
                .collect();
            let mean = w.iter().copied().sum::<Vec3>() / n as f32;
            let m2 = w.iter().map(|v| (v.z * v.z) as f64).sum::<f64>() / n as f64;
            assert!(w
                .iter()
                .all(|v| (v.length() - 1.0).abs() < 1e-5 && v.z > 0.0));
            assert!((mean.z - 2.0 / 3.0).abs() < 1e-3, "E[z] {}", mean.z);
            assert!((m2 - 0.5).abs() < 1e-6, "E[z²] {m2}");
            assert!(
                mean.x.abs() < 1e-3 && mean.y.abs() < 1e-3,
                "E[x,y] {mean:?}"
            );
        }
    }

    #[test]
    fn spherical_fibonacci_sphere_and_hemisphere_are_uniform() {
        let n = 4096;
        let sphere = (0..n)
            .map(|i| spherical_fibonacci_sphere(i, n, 0.2))
            .sum::<Vec3>()
            / n as f32;
        assert!(sphere.length() < 1e-3);
        // Uniform hemisphere: E[z] = 1/2, E[z²] = 1/3.
        let z: Vec<f64> = (0..n)
            .map(|i| spherical_fibonacci_uniform_hemisphere(i, n, 0.0).z as f64)
            .collect();
        assert!((z.iter().sum::<f64>() / n as f64 - 0.5).abs() < 1e-6);
        assert!((z.iter().map(|z| z * z).sum::<f64>() / n as f64 - 1.0 / 3.0).abs() < 1e-3);
        // n = 0 counts as one point: z = 0, φ = 0.
        assert!((spherical_fibonacci_sphere(3, 0, 0.0) - Vec3::X).length() < 1e-6);
    }
}
