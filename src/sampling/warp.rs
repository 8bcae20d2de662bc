//! Warps from the unit square to the domains the integrators sample, each with its density.
//!
//! Naming follows the measure: `square_to_X` maps u ∈ [0,1)² to X, `square_to_X_pdf` is the density
//! of the result with respect to X's natural measure (solid angle for directions, area for points).

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// Uniform point on the unit disk (Shirley–Chiu concentric map: keeps strata compact, which matters
/// for quasi-Monte Carlo points).
pub fn square_to_uniform_disk_concentric(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, (PI / 4.0) * (o.y / o.x))
    } else {
        (o.y, PI / 2.0 - (PI / 4.0) * (o.x / o.y))
    };
    Vec2::new(r * theta.cos(), r * theta.sin())
}

/// Cosine-weighted direction on the +z hemisphere (Malley: lift the concentric disk).
/// Density `cos θ / π` per solid angle.
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = square_to_uniform_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Density of [`square_to_cosine_hemisphere`]: `max(cos θ, 0) / π`.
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
pub fn square_to_uniform_triangle(u: Vec2) -> Vec2 {
    let su = u.x.sqrt();
    Vec2::new(1.0 - su, u.y * su)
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
}
