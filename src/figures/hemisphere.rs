//! Cosine-weighted hemisphere samples: pseudo-random, Halton, and the spherical Fibonacci set.
//!
//! Random and Halton points are the renderer's own (pixel (0, 0) of a 1 × 1 film, the film pair
//! of dimensions) lifted by Malley's method, [`square_to_cosine_hemisphere`]; the Fibonacci set
//! is [`spherical_fibonacci_cosine_hemisphere`], `z_i = sqrt(1 − (i + ½)/n)`, `φ_i = 2π{i/Φ}`.
//! The picture is the projected disk (x, y) of each direction: a cosine-weighted set is uniform
//! on that disk, so clumps and holes show directly.
//!
//! The measured errors are of two estimates with closed forms under the density `cos θ/π`:
//! the smooth `E[cos θ] = 2/3`, and the indicator of the projected half-plane x > c, whose
//! expectation is the disk segment's area over π, `(acos c − c sqrt(1 − c²))/π`. One point set
//! each (no replicates: this is a picture, the convergence study carries the statistics); for
//! random the expected RMSE, `sqrt(Var/n)`, is printed beside it.

use super::plot::{disk_scatter_png, kind_color};
use super::{markdown_table, sci};
use crate::error::Result;
use crate::sampling::warp::{spherical_fibonacci_cosine_hemisphere, square_to_cosine_hemisphere};
use crate::sampling::{Sampler, SamplerKind};
use glam::{Vec2, Vec3};
use plotters::style::RGBColor;
use std::path::Path;

/// Points per set in the figure.
pub const POINTS: u32 = 256;

/// The x of the half-plane indicator, `c`.
pub const HALF_PLANE_X: f64 = 0.3;

/// The three point sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HemisphereSet {
    /// PCG32 points, lifted.
    Random,
    /// Scrambled Halton points, lifted.
    Halton,
    /// The cosine-weighted spherical Fibonacci set.
    Fibonacci,
}

impl HemisphereSet {
    /// All three, in figure order.
    pub const ALL: [HemisphereSet; 3] = [
        HemisphereSet::Random,
        HemisphereSet::Halton,
        HemisphereSet::Fibonacci,
    ];

    /// Name in tables and file names.
    pub fn name(self) -> &'static str {
        match self {
            HemisphereSet::Random => "random",
            HemisphereSet::Halton => "halton",
            HemisphereSet::Fibonacci => "fibonacci",
        }
    }
}

/// `n` cosine-weighted directions of `set` (seed 0).
pub fn cosine_directions(set: HemisphereSet, n: u32) -> Vec<Vec3> {
    let lifted = |kind| {
        let sampler = Sampler::new(kind, 0, (1, 1));
        (0..n)
            .map(|i| square_to_cosine_hemisphere(sampler.pixel_sample(0, 0, i).next_2d()))
            .collect()
    };
    match set {
        HemisphereSet::Random => lifted(SamplerKind::Random),
        HemisphereSet::Halton => lifted(SamplerKind::Halton),
        HemisphereSet::Fibonacci => (0..n)
            .map(|i| spherical_fibonacci_cosine_hemisphere(i, n, 0.0))
            .collect(),
    }
}

/// `E[cos θ]` under the density `cos θ / π`: `∫ cos² θ dω / π = 2/3`.
pub const MEAN_COSINE: f64 = 2.0 / 3.0;

/// Probability of `x > c` under `cos θ / π` (uniform on the projected disk): the segment area
/// over π, `(acos c − c sqrt(1 − c²))/π`.
pub fn half_plane_probability(c: f64) -> f64 {
    let c = c.clamp(-1.0, 1.0);
    (c.acos() - c * (1.0 - c * c).sqrt()) / std::f64::consts::PI
}

/// The measured errors of one set.
#[derive(Clone, Debug)]
pub struct HemisphereRow {
    /// The set.
    pub set: HemisphereSet,
    /// The directions.
    pub directions: Vec<Vec3>,
    /// `|mean cos θ − 2/3|`.
    pub cosine_error: f64,
    /// `|fraction with x > c − P(x > c)|`.
    pub half_plane_error: f64,
}

/// The study: the three sets at `n` points.
#[derive(Clone, Debug)]
pub struct HemisphereStudy {
    /// Points per set.
    pub n: u32,
    /// One row per set, in [`HemisphereSet::ALL`] order.
    pub rows: Vec<HemisphereRow>,
}

/// Draws the three sets and measures their errors.
pub fn hemisphere_study(n: u32) -> HemisphereStudy {
    let n = n.max(1);
    let p_half = half_plane_probability(HALF_PLANE_X);
    let rows = HemisphereSet::ALL
        .iter()
        .map(|&set| {
            let directions = cosine_directions(set, n);
            let mean_cos = directions.iter().map(|d| d.z as f64).sum::<f64>() / n as f64;
            let fraction = directions
                .iter()
                .filter(|d| d.x as f64 > HALF_PLANE_X)
                .count() as f64
                / n as f64;
            HemisphereRow {
                set,
                directions,
                cosine_error: (mean_cos - MEAN_COSINE).abs(),
                half_plane_error: (fraction - p_half).abs(),
            }
        })
        .collect();
    HemisphereStudy { n, rows }
}

impl HemisphereStudy {
    /// `hemisphere-<set>.png`: the projected disk, 320 × 320.
    ///
    /// # Errors
    /// A file cannot be written.
    pub fn write_pictures(&self, out: &Path) -> Result<()> {
        for row in &self.rows {
            let color = match row.set {
                HemisphereSet::Random => kind_color(SamplerKind::Random),
                HemisphereSet::Halton => kind_color(SamplerKind::Halton),
                HemisphereSet::Fibonacci => RGBColor(20, 20, 20),
            };
            let disk: Vec<Vec2> = row.directions.iter().map(|d| Vec2::new(d.x, d.y)).collect();
            disk_scatter_png(
                &out.join(format!("hemisphere-{}.png", row.set.name())),
                320,
                &disk,
                color,
            )?;
        }
        Ok(())
    }

    /// The error table as markdown.
    pub fn markdown(&self) -> String {
        let n = self.n as f64;
        let p = half_plane_probability(HALF_PLANE_X);
        // Var[cos θ] = E[cos² θ] − 4/9 = 1/2 − 4/9 = 1/18.
        let expected = [(1.0 / 18.0 / n).sqrt(), (p * (1.0 - p) / n).sqrt()];
        let mut s = format!(
            "## Cosine-weighted hemisphere samples\n\n{} directions per set; pictures \
             `hemisphere-{{random,halton,fibonacci}}.png` show the projected disk. Errors of \
             one set each; random's expected RMSE is sqrt(Var/n).\n\n",
            self.n
        );
        let header = [
            "set".to_string(),
            "|mean cos θ − 2/3|".to_string(),
            format!("|P̂(x > {HALF_PLANE_X}) − P|"),
        ];
        let mut rows: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|r| {
                vec![
                    r.set.name().to_string(),
                    sci(r.cosine_error),
                    sci(r.half_plane_error),
                ]
            })
            .collect();
        rows.push(vec![
            "random, expected RMSE".to_string(),
            sci(expected[0]),
            sci(expected[1]),
        ]);
        s.push_str(&markdown_table(&header, &rows));
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_plane_probability_limits_and_symmetry() {
        assert!((half_plane_probability(0.0) - 0.5).abs() < 1e-15);
        assert!(half_plane_probability(1.0).abs() < 1e-15);
        assert!((half_plane_probability(-1.0) - 1.0).abs() < 1e-15);
        let c = 0.37;
        assert!((half_plane_probability(c) + half_plane_probability(-c) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn fibonacci_and_halton_directions_integrate_the_cosine_far_better_than_random_expects() {
        // Random's RMSE for the mean cosine at n = 256 is sqrt(1/18/256) = 0.0147; the
        // low-discrepancy sets must be below a quarter of it (Fibonacci: midpoint rule in z²,
        // error O(1/n²); Halton: O(log² n / n)). Random itself must be within 4 RMSE.
        let study = hemisphere_study(POINTS);
        let rmse = (1.0f64 / 18.0 / POINTS as f64).sqrt();
        for row in &study.rows {
            assert!(row.directions.iter().all(|d| d.z >= 0.0 && d.is_finite()));
            match row.set {
                HemisphereSet::Random => assert!(row.cosine_error < 4.0 * rmse),
                _ => assert!(
                    row.cosine_error < 0.25 * rmse,
                    "{}: {}",
                    row.set.name(),
                    row.cosine_error
                ),
            }
        }
    }
}
