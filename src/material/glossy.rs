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

    /// `cos^n α` with `cos α = ŵi·R(ŵo)`, in f64 for renormalised directions (see module doc):
    /// `cos α = (wi·R(wo)) / √(|wi|²|R(wo)|²)`, one root and one division (normalising each
    /// direction took two of each, and their latency was most of the lobe's cost), 0 beyond 90°.
    #[inline]
    fn phong_cosine_power(&self, wo: Vec3, wi: Vec3) -> f64 {
        let (r, wi) = (reflect_local(wo).as_dvec3(), wi.as_dvec3());
        let dot = r.dot(wi);
        // (Also 0 for a zero-length or NaN direction.)
        if !(dot > 0.0) {
            return 0.0;
        }
        let cos_alpha = (dot / (r.length_squared() * wi.length_squared()).sqrt()).min(1.0);
        power(cos_alpha, self.exponent)
    }

    /// `Kd/π + Ks·(n+2)/(2π)·cos^n α` on the side of `wo`, 0 across the surface.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        let Some((wo, wi)) = reflection_configuration(wo, wi) else {
            return Vec3::ZERO;
        };
        let lobe = self.lobe_scale() * self.phong_cosine_power(wo, wi);
        self.kd * FRAC_1_PI + self.ks * lobe as f32
    }

    /// (n+2)/(2π), the lobe's normalisation in [`Glossy::eval`], in f64.
    #[inline]
    pub(crate) fn lobe_scale(&self) -> f64 {
        (self.exponent as f64 + 2.0) / (2.0 * std::f64::consts::PI)
    }

    /// n as an integer where [`Glossy::eval`] raises cos α to it by squarings (see [`power`]):
    /// the form whose lanes the gather computes side by side.
    #[inline]
    pub(crate) fn integer_exponent(&self) -> Option<u32> {
        squared(self.exponent)
    }

    /// Mixture density `P_d·cos θi/π + (1 − P_d)·(n+1)/(2π)·cos^n α` on the side of `wo`, 0
    /// across the surface (where `sample` returns `None`).
    #[inline]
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

/// Exponents up to this are raised by [`power`]'s squarings (at most 21 products).
const SQUARING_EXPONENTS: f32 = (1 << 20) as f32;

/// `x^n` for x in (0, 1] and a Phong exponent n ≥ 0: for an integer n up to
/// [`SQUARING_EXPONENTS`] (MTL's `Ns` mostly is one) by repeated squaring, else `powf`.
///
/// Why: the glossy lobe is evaluated for every VPL at every glossy receiver, and `powf` was 11 %
/// of `ir`'s time on `scenes/cornell-glossy` (perf, docs/performance.md "Eighteenth round").
/// The squarings are plain f64 products in a fixed order, so every build gives the same bits
/// (`f64::powi` promises no precision and may differ between builds). Each product rounds once,
/// and a rounding error in a factor raised to 2^k grows 2^k-fold, so the relative error is at most
/// about 2n·2⁻⁵³: 2e-12 at n = 1e4, far below f32's 6e-8 (the test below compares with `powf`).
#[inline]
fn power(x: f64, n: f32) -> f64 {
    let Some(mut bits) = squared(n) else {
        return x.powf(n as f64);
    };
    let (mut base, mut product) = (x, 1.0f64);
    while bits != 0 {
        if bits & 1 == 1 {
            product *= base;
        }
        base *= base;
        bits >>= 1;
    }
    product
}

/// n as an integer where [`power`] squares (an integer up to [`SQUARING_EXPONENTS`]).
#[inline]
fn squared(n: f32) -> Option<u32> {
    (n.fract() == 0.0 && n <= SQUARING_EXPONENTS).then_some(n as u32)
}

#[cfg(test)]
mod power_tests {
    use super::power;

    #[test]
    fn squarings_agree_with_powf() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for n in [
            0.0f32, 1.0, 2.0, 3.0, 20.0, 200.0, 1e4, 12_345.0, 1e6, 20.5, 96.078_43,
        ] {
            for _ in 0..2000 {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                // Cosines spread over (0, 1], most of them near 1 where a sharp lobe lives.
                let t = (state >> 11) as f64 / (1u64 << 53) as f64;
                let x = (1.0 - t * t * t).max(1e-300);
                let (got, want) = (power(x, n), x.powf(n as f64));
                // The doc's bound, 2n·2⁻⁵³, with room for powf's own rounding.
                let bound = (2.0 * n as f64 + 8.0) * f64::EPSILON / 2.0;
                if want > 1e-290 {
                    assert!(
                        ((got - want) / want).abs() <= bound,
                        "{x}^{n}: {got} against powf's {want}"
                    );
                } else {
                    assert!(got <= 1e-280, "{x}^{n}: {got} against powf's {want}");
                }
            }
        }
        assert_eq!(power(1.0, 1e4), 1.0);
        assert_eq!(power(0.5, 0.0), 1.0);
    }
}
