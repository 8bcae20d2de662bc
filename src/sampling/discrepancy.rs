//! The L2-star discrepancy, computed exactly, and the table of it for every sampler.
//!
//! `T_n² = ∫_{[0,1]^d} (#{x_i ∈ [0, t)}/n − vol[0, t))² dt`, by Warnock's formula (1972), in
//! O(n²·d):
//! `T_n² = 3^{−d} − (2^{1−d}/n) Σ_i Π_k (1 − x_{ik}²) + (1/n²) Σ_{i,j} Π_k (1 − max(x_{ik}, x_{jk}))`.
//! For n independent uniform points `E[T_n²] = (2^{−d} − 3^{−d}) / n` (the variance of the
//! indicator, integrated), so random points have RMS discrepancy `sqrt((2^{−d} − 3^{−d})/n)`:
//! the reference line of the table and of the tests.
//!
//! [`discrepancy_table`] measures the first two dimensions of one pixel's samples (the in-pixel
//! film position, what anti-aliasing integrates) for each [`SamplerKind`], n = 2^4 … 2^14, as the
//! RMS over a few seeds (every kind is randomised). docs/sampling.md holds its output; regenerate
//! with `cargo test --release --lib sampling::discrepancy -- --ignored --nocapture`.

use super::lattice::FibonacciLattice;
use super::{Sampler, SamplerKind};

/// Exact L2-star discrepancy of points in [0, 1)^D (Warnock's formula); `None` when empty.
pub fn l2_star_discrepancy<const D: usize>(points: &[[f64; D]]) -> Option<f64> {
    if points.is_empty() {
        return None;
    }
    let n = points.len() as f64;
    let d = D as i32;
    let single: f64 = points
        .iter()
        .map(|p| p.iter().map(|x| 1.0 - x * x).product::<f64>())
        .sum();
    let mut pairs = 0.0;
    for (i, p) in points.iter().enumerate() {
        // Diagonal term once, the symmetric off-diagonal terms twice.
        pairs += p.iter().map(|x| 1.0 - x).product::<f64>();
        let mut row = 0.0;
        for q in &points[..i] {
            let mut prod = 1.0;
            for k in 0..D {
                prod *= 1.0 - p[k].max(q[k]);
            }
            row += prod;
        }
        pairs += 2.0 * row;
    }
    let t2 = 3f64.powi(-d) - 2f64.powi(1 - d) / n * single + pairs / (n * n);
    Some(t2.max(0.0).sqrt())
}

/// RMS L2-star discrepancy of n independent uniform points in d dimensions,
/// `sqrt((2^{−d} − 3^{−d}) / n)`.
pub fn random_expected_discrepancy(n: usize, d: i32) -> f64 {
    ((2f64.powi(-d) - 3f64.powi(-d)) / n as f64).sqrt()
}

/// The first two dimensions of `n` samples of one pixel of a 64 × 64 film.
pub fn pixel_points(kind: SamplerKind, seed: u64, n: u32) -> Vec<[f64; 2]> {
    let sampler = Sampler::new(kind, seed, (64, 64)).with_samples_per_pixel(n);
    (0..n)
        .map(|s| {
            let u = sampler.pixel_sample(17, 42, s).next_2d();
            [u.x as f64, u.y as f64]
        })
        .collect()
}

/// RMS over `seeds` of the discrepancy of [`pixel_points`].
pub fn rms_pixel_discrepancy(kind: SamplerKind, n: u32, seeds: u64) -> f64 {
    let sum: f64 = (1..=seeds)
        .map(|seed| {
            l2_star_discrepancy(&pixel_points(kind, seed, n))
                .unwrap_or(0.0)
                .powi(2)
        })
        .sum();
    (sum / seeds.max(1) as f64).sqrt()
}

/// The Markdown table of [`rms_pixel_discrepancy`] (4 seeds) for every kind at n = 2^4 … 2^max_log2,
/// with the expected value for random points and the fitted slope of log T against log n; then
/// the Fibonacci lattice at the Fibonacci numbers in the same range.
pub fn discrepancy_table(max_log2: u32) -> String {
    use rayon::prelude::*;
    let sizes: Vec<u32> = (4..=max_log2).map(|m| 1u32 << m).collect();
    let mut out = String::from("| n |");
    for kind in SamplerKind::ALL {
        out += &format!(" {} |", kind.name());
    }
    out += " random, expected |\n|---|";
    out += &"---|".repeat(SamplerKind::ALL.len() + 1);
    out.push('\n');
    let columns: Vec<Vec<f64>> = SamplerKind::ALL
        .par_iter()
        .map(|&kind| {
            sizes
                .par_iter()
                .map(|&n| rms_pixel_discrepancy(kind, n, 4))
                .collect()
        })
        .collect();
    for (row, &n) in sizes.iter().enumerate() {
        out += &format!("| {n} |");
        for column in &columns {
            out += &format!(" {:.3e} |", column[row]);
        }
        out += &format!(" {:.3e} |\n", random_expected_discrepancy(n as usize, 2));
    }
    out += "| slope |";
    for column in &columns {
        out += &format!(" {:.2} |", fitted_slope(&sizes, column));
    }
    out += " -0.50 |\n\n| Fibonacci n | Fibonacci lattice (unshifted) |\n|---|---|\n";
    for m in 3..=47 {
        let Some(lattice) = FibonacciLattice::new(m) else {
            continue;
        };
        if lattice.len() < 16 || lattice.len() > 1 << max_log2 {
            continue;
        }
        let points: Vec<[f64; 2]> = lattice.points().map(|p| [p.x as f64, p.y as f64]).collect();
        let t = l2_star_discrepancy(&points).unwrap_or(0.0);
        out += &format!("| {} | {:.3e} |\n", lattice.len(), t);
    }
    out
}

/// Least-squares slope of log y against log n.
pub fn fitted_slope(n: &[u32], y: &[f64]) -> f64 {
    let points: Vec<(f64, f64)> = n
        .iter()
        .zip(y)
        .map(|(&n, &y)| ((n as f64).ln(), y.ln()))
        .collect();
    let count = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / count, b + p.1 / count));
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + (p.0 - mx) * (p.1 - my), b + (p.0 - mx) * (p.0 - mx))
    });
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warnock_formula_matches_the_closed_form_for_one_point() {
        // One point x in 1-D: T² = ∫_0^1 (1[x<t] − t)² dt = 1/3 − x + x²... computed: x³/3 + ∫_x^1 (1−t)² = x³/3 + (1−x)³/3.
        for x in [0.0, 0.25, 0.5, 0.9] {
            let t = l2_star_discrepancy(&[[x]]).unwrap_or(-1.0);
            let exact = ((x * x * x + (1.0 - x) * (1.0 - x) * (1.0 - x)) / 3.0f64).sqrt();
            assert!((t - exact).abs() < 1e-12, "x={x}: {t} vs {exact}");
        }
        assert_eq!(l2_star_discrepancy::<2>(&[]), None);
    }

    #[test]
    fn random_points_have_the_expected_discrepancy() {
        // E[T²] = (1/4 − 1/9)/n; over 32 seeds the mean of T² has a relative standard error of
        // roughly sqrt(2/32) = 0.25 (T² is about χ²-like), so a factor-of-two band cannot fail by chance.
        let n = 256;
        let mean_t2: f64 = (1..=32)
            .map(|seed| {
                l2_star_discrepancy(&pixel_points(SamplerKind::Random, seed, n))
                    .unwrap_or(0.0)
                    .powi(2)
            })
            .sum::<f64>()
            / 32.0;
        let expected = random_expected_discrepancy(n as usize, 2).powi(2);
        assert!(
            mean_t2 > 0.5 * expected && mean_t2 < 2.0 * expected,
            "{mean_t2} vs {expected}"
        );
    }

    #[test]
    fn quasi_random_sets_beat_random_and_decrease_faster_than_sqrt_n() {
        let random_1024 = random_expected_discrepancy(1024, 2);
        // Nets and Halton: O(log n / n), about 10× below random's n^-1/2 at n = 2^10; jittered
        // O(n^-3/4), about 5× below: a factor 4 separates them. The shifted lattice is measured at
        // 3.7× (docs/sampling.md: the anchored L2-star measure is not its design criterion), so it
        // gets a factor 2.
        for (kind, factor) in [
            (SamplerKind::Halton, 0.25),
            (SamplerKind::Sobol, 0.25),
            (SamplerKind::Jittered, 0.25),
            (SamplerKind::Lattice, 0.5),
        ] {
            let t_1024 = rms_pixel_discrepancy(kind, 1024, 2);
            assert!(
                t_1024 < factor * random_1024,
                "{}: {t_1024} vs {random_1024}",
                kind.name()
            );
            // Slope over 2^6 … 2^12 steeper than −0.5 (random) by a clear margin.
            let sizes = [64u32, 256, 1024, 4096];
            let t: Vec<f64> = sizes
                .iter()
                .map(|&n| rms_pixel_discrepancy(kind, n, 2))
                .collect();
            let slope = fitted_slope(&sizes, &t);
            assert!(slope < -0.7, "{}: slope {slope}", kind.name());
        }
    }

    #[test]
    #[ignore = "prints the discrepancy table of docs/sampling.md (about a minute on 2 cores)"]
    fn print_discrepancy_table() {
        println!("{}", discrepancy_table(14));
    }
}
