//! Lambertian reflection: `f_s = ρ/π` on the side of `wo`, on either side of the surface.
//!
//! Sampled by the cosine-weighted hemisphere, `p(wi) = |cos θi|/π`, so the sample weight is `ρ`
//! exactly. Two-sided (walls seen from behind still reflect); no transmission.

use super::{reflection_configuration, BsdfSample};
use crate::sampling::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// Lambertian BSDF with albedo ρ (each channel between 0 and 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diffuse {
    /// Albedo ρ (`Kd`).
    pub albedo: Vec3,
}

impl Diffuse {
    /// Lambertian surface of albedo `albedo`.
    pub fn new(albedo: Vec3) -> Self {
        Diffuse { albedo }
    }

    /// `ρ/π` when `wo` and `wi` are on the same side, else 0.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        match reflection_configuration(wo, wi) {
            Some(_) => self.albedo * FRAC_1_PI,
            None => Vec3::ZERO,
        }
    }

    /// `|cos θi|/π` on the side of `wo`, else 0.
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match reflection_configuration(wo, wi) {
            Some((_, wi)) => square_to_cosine_hemisphere_pdf(wi),
            None => 0.0,
        }
    }

    /// Cosine-weighted `wi` on the side of `wo`; weight ρ.
    #[inline]
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        let w = square_to_cosine_hemisphere(u);
        if w.z <= 0.0 {
            return None;
        }
        let pdf = square_to_cosine_hemisphere_pdf(w);
        let wi = if wo.z < 0.0 {
            Vec3::new(w.x, w.y, -w.z)
        } else {
            w
        };
        Some(BsdfSample {
            wi,
            weight: self.albedo,
            pdf,
            delta: false,
        })
    }
}
