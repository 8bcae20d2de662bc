//! Glossy reflection: Lambertian plus the energy-conserving normalised modified Phong lobe
//! (Lafortune & Willems 1994, "Using the modified Phong reflectance model for physically based
//! rendering"):
//!
//! `f_s(wo, wi) = Kd/π + Ks·(n+2)/(2π)·cos^n α`, `cos α = max(wi · R(wo), 0)`, `R(wo) = (−x, −y, z)`.
//!
//! The factor (n+2)/(2π) makes the lobe's directional albedo exactly Ks at normal incidence
//! (`∫ cos^n α cos θ dω = 2π/(n+2)` when R(wo) = n) and smaller elsewhere, so Kd + Ks ≤ 1 conserves
//! energy. The lobe is symmetric in wo and wi (`wi·R(wo) = wo·R(wi)`): reciprocal, so radiance and
//! importance transport share it.
//!
//! Sampling: pick the lobe with probability proportional to the luminance of Kd and Ks, then
//! cosine-hemisphere or `cos^n α` around R(wo) with density `(n+1)/(2π) cos^n α`. Phong
//! directions below the surface are returned as `None`; `pdf` is the mixture density over the
//! directions `sample` can return, so it integrates to less than one by exactly the probability of
//! `None`. Two-sided: a configuration below the surface is mirrored onto the upper side.
//!
//! Numerics for stiff lobes (Ns up to 1e4 and beyond): the sampler forms `sin² α = −expm1(2 ln u /
//! (n+1))` instead of `1 − cos² α` (which cancels catastrophically when cos α ≈ 1 − 1e-5), and the
//! evaluation forms `cos^n α` in f64 from renormalised directions: a direction of length 1 + 1e-7
//! (ordinary f32 rounding) would otherwise scale the lobe by (1 + 1e-7)^n, 1e-3 at n = 1e4, which
//! the chi-square test detected as a 1.5e-4 error in the lobe's total probability.

use super::{luminance, reflect_local, reflection_configuration, BsdfSample};
use crate::geometry::Frame;
use crate::sampling::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// Lambertian + normalised modified Phong.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Glossy {
    /// Diffuse albedo `Kd`.
    pub kd: Vec3,
    /// Specular albedo `Ks` (the Phong lobe's albedo at normal incidence).
    pub ks: Vec3,
    /// Phong exponent `n` (`Ns`), ≥ 0.
    pub exponent: f32,
    /// Probability of sampling the diffuse lobe: `lum(Kd)/(lum(Kd) + lum(Ks))`.
    diffuse_probability: f32,
}

impl Glossy {
    /// Glossy BSDF. The caller guarantees Kd, Ks ≥ 0 with Kd + Ks ≤ 1 and a finite `exponent` ≥ 0
    /// ([`super::Material::from_params`] validates MTL input).
    pub fn new(kd: Vec3, ks: Vec3, exponent: f32) -> Self {
        let (d, s) = (luminance(kd), luminance(ks));
        let diffuse_probability = if d + s > 0.0 { d / (d + s) } else { 0.5 };
        Glossy {
            kd,
            ks,
            exponent: exponent.max(0.0),
            diffuse_probability,
        }
    }

    /// Probability that [`Glossy::sample`] picks the diffuse lobe, `P_d`.
    pub fn diffuse_probability(&self) -> f32 {
        self.diffuse_probability
    }

    /// `cos^n α` with `cos α = ŵi·R(ŵo)`, in f64 with both directions renormalised (see module
    /// doc), 0 beyond 90°.
    fn phong_cosine_power(&self, wo: Vec3, wi: Vec3) -> f64 {
        let r = reflect_local(wo).as_dvec3().normalize_or_zero();
        let cos_alpha = r.dot(wi.as_dvec3().normalize_or_zero()).min(1.0);
        if cos_alpha <= 0.0 {
            0.0
        } else {
            cos_alpha.powf(self.exponent as f64)
        }
    }

    /// `Kd/π + Ks·(n+2)/(2π)·cos^n α` on the side of `wo`, 0 across the surface.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        let Some((wo, wi)) = reflection_configuration(wo, wi) else {
            return Vec3::ZERO;
        };
        let n = self.exponent as f64;
        let lobe = (n + 2.0) / (2.0 * std::f64::consts::PI) * self.phong_cosine_power(wo, wi);
        self.kd * FRAC_1_PI + self.ks * lobe as f32
    }

    /// Mixture density `P_d·cos θi/π + (1 − P_d)·(n+1)/(2π)·cos^n α` on the side of `wo`, 0
    /// across the surface (where `sample` returns `None`).
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let Some((wo, wi)) = reflection_configuration(wo, wi) else {
            return 0.0;
        };
        let n = self.exponent as f64;
        let lobe = (n + 1.0) / (2.0 * std::f64::consts::PI) * self.phong_cosine_power(wo, wi);
        let p_d = self.diffuse_probability;
        p_d * square_to_cosine_hemisphere_pdf(wi) + (1.0 - p_d) * lobe as f32
    }

    /// `wi` from the lobe `u_lobe` picks; weight `f·|cos θi|/pdf` with the mixture pdf.
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        let side = wo.z.signum();
        let wo_up = Vec3::new(wo.x, wo.y, wo.z.abs());
        let wi_up = if u_lobe < self.diffuse_probability {
            square_to_cosine_hemisphere(u)
        } else {
            self.sample_phong_lobe(wo_up, u)
        };
        if wi_up.z.is_nan() || wi_up.z <= 0.0 {
            return None;
        }
        let wi = Vec3::new(wi_up.x, wi_up.y, side * wi_up.z);
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let weight = self.eval(wo, wi) * wi_up.z / pdf;
        Some(BsdfSample {
            wi,
            weight,
            pdf,
            delta: false,
        })
    }

    /// Direction with density `(n+1)/(2π) cos^n α` around `R(wo)` (over the whole sphere of
    /// directions with α < 90°): `cos α = u^(1/(n+1))`, φ = 2π u₂. Formed as
    /// `r + (r (cos α − 1) + sin α (s cos φ + t sin φ))` with `cos α − 1 = expm1(ln u/(n+1))`, so
    /// the only rounding of the narrow lobe's offset from r is the final one: f32 cannot hold
    /// `cos α` near 1 to better than 6e-8, which is 1e-3 of `1 − cos α` at n = 1e4.
    pub(super) fn sample_phong_lobe(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let log_u = u.x.max(f32::MIN_POSITIVE).ln() / (self.exponent + 1.0);
        let cos_alpha_minus_one = log_u.exp_m1();
        let sin_alpha = (-(2.0 * log_u).exp_m1()).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        let frame = Frame::from_normal(reflect_local(wo).normalize());
        let offset =
            frame.n * cos_alpha_minus_one + (frame.s * phi.cos() + frame.t * phi.sin()) * sin_alpha;
        frame.n + offset
    }
}
