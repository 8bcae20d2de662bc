//! Smooth dielectric interface (glass, `illum 7`): Fresnel reflection plus Snell refraction, both
//! delta lobes.
//!
//! The local normal +z points to the outside (the medium of index 1); `wo.z > 0` means the path
//! arrives from outside (entering, `η = Ni`), `wo.z < 0` from inside (leaving, `η = 1/Ni`).
//! Reflection is chosen with probability F (the Fresnel reflectance, 1 under total internal
//! reflection), refraction with 1 − F, so each lobe's weight is its throughput divided by its
//! probability: 1 for reflection and, for refraction, `(η_i/η_t)²` in [`TransportMode::Radiance`]
//! and 1 in [`TransportMode::Importance`].
//!
//! Why the mode matters (Veach's thesis §5.2, pbrt-v4 §9.5.2): radiance divided by the squared
//! index, L/η², is what is invariant along a ray across an interface, so radiance arriving from
//! the side of wi and leaving on the side of wo is scaled by `(η_wo/η_wi)² = 1/η²` with
//! `η = η_wi/η_wo` the relative index seen from wo (pbrt's (η_i/η_t)², its "i" being the side of wo).
//! Importance (light paths, VPL flux) flows the other way and is not scaled, since the adjoint
//! BSDF of refraction lacks that factor. Colourless: Kd and Ks are ignored (documented choice).

use super::fresnel::{fresnel_dielectric, refract_local};
use super::{reflect_local, BsdfSample, TransportMode};
use glam::Vec3;

/// Smooth dielectric of relative index `eta` (inside over outside).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dielectric {
    /// Index of refraction `Ni` of the inside, relative to the outside.
    pub eta: f32,
}

impl Dielectric {
    /// Interface with index `eta` > 0 inside.
    pub fn new(eta: f32) -> Self {
        Dielectric { eta }
    }

    /// Relative index η_t/η_i as seen from the side of `wo`.
    pub fn relative_eta(&self, wo: Vec3) -> f32 {
        if wo.z > 0.0 {
            self.eta
        } else {
            1.0 / self.eta
        }
    }

    /// Fresnel reflectance for `wo` (1 under total internal reflection).
    pub fn reflectance(&self, wo: Vec3) -> f32 {
        fresnel_dielectric(wo.z.abs(), self.relative_eta(wo))
    }

    /// Reflection if `u_lobe < F`, else refraction (see the module doc for weights).
    pub fn sample(&self, wo: Vec3, u_lobe: f32, mode: TransportMode) -> Option<BsdfSample> {
        let eta = self.relative_eta(wo);
        let f = fresnel_dielectric(wo.z.abs(), eta);
        if u_lobe < f {
            return Some(BsdfSample {
                wi: reflect_local(wo),
                weight: Vec3::ONE,
                pdf: f,
                delta: true,
            });
        }
        // Reached only when F < 1, so refraction exists (up to rounding, handled by `?`).
        let wi = refract_local(wo, eta)?;
        let scale = match mode {
            TransportMode::Radiance => 1.0 / (eta * eta),
            TransportMode::Importance => 1.0,
        };
        Some(BsdfSample {
            wi,
            weight: Vec3::splat(scale),
            pdf: 1.0 - f,
            delta: true,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Bsdf;
    use glam::Vec2;

    fn direction(theta_degrees: f32) -> Vec3 {
        let t = theta_degrees.to_radians();
        Vec3::new(t.sin() * 0.6, t.sin() * 0.8, t.cos())
    }

    /// Fraction of `n` stratified `u_lobe` values that reflect, and the two lobe probabilities.
    fn lobe_statistics(glass: &Dielectric, wo: Vec3, n: usize) -> (f64, f32, f32) {
        let (mut reflected, mut p_reflect, mut p_transmit) = (0usize, 0.0, 0.0);
        for i in 0..n {
            let u = (i as f32 + 0.5) / n as f32;
            let s = glass.sample(wo, u, TransportMode::Radiance).unwrap();
            assert!(s.delta && (s.wi.length() - 1.0).abs() < 1e-5);
            if s.wi.z * wo.z > 0.0 {
                reflected += 1;
                p_reflect = s.pdf;
            } else {
                p_transmit = s.pdf;
            }
        }
        (reflected as f64 / n as f64, p_reflect, p_transmit)
    }

    #[test]
    fn lobe_probabilities_sum_to_one_and_match_fresnel() {
        // Stratified u_lobe: the reflected fraction equals F up to one stratum (1/n).
        let glass = Dielectric::new(1.5);
        let n = 20_000;
        for theta in [0.0, 20.0, 45.0, 70.0, 89.0, 180.0, 160.0, 140.0] {
            let wo = direction(theta);
            let f = glass.reflectance(wo);
            let (fraction, p_r, p_t) = lobe_statistics(&glass, wo, n);
            assert!(
                (fraction - f as f64).abs() <= 1.0 / n as f64,
                "θ={theta}: {fraction} vs {f}"
            );
            assert!((p_r - f).abs() < 1e-6 && (p_t - (1.0 - f)).abs() < 1e-6);
            assert!((p_r + p_t - 1.0).abs() < 1e-6);
        }
        // Normal incidence: F = ((1.5 − 1)/(1.5 + 1))² = 0.04.
        assert!((glass.reflectance(Vec3::Z) - 0.04).abs() < 1e-6);
    }

    #[test]
    fn total_internal_reflection_beyond_the_critical_angle() {
        let glass = Dielectric::new(1.5);
        let critical = (1.0f32 / 1.5).asin().to_degrees(); // 41.81°
        for theta in [critical + 0.5, 60.0, 85.0] {
            let wo = direction(180.0 - theta); // inside the glass
            for u in [0.0, 0.5, 0.999_999] {
                let s = glass.sample(wo, u, TransportMode::Radiance).unwrap();
                assert!(s.pdf == 1.0 && s.weight == Vec3::ONE && s.wi.z < 0.0);
            }
        }
        let inside_below = direction(180.0 - (critical - 0.5));
        assert!(
            glass.reflectance(inside_below) < 1.0,
            "refraction just below the critical angle"
        );
    }

    #[test]
    fn transmitted_radiance_is_scaled_by_relative_index_squared_only_in_radiance_mode() {
        let glass = Dielectric::new(1.5);
        let transmit = |wo: Vec3, mode| glass.sample(wo, 0.999_9, mode).unwrap();
        let entering = direction(30.0);
        let r = transmit(entering, TransportMode::Radiance);
        let i = transmit(entering, TransportMode::Importance);
        assert!(r.wi.z < 0.0 && r.wi == i.wi);
        assert!((r.weight.x - 1.0 / 2.25).abs() < 1e-6 && i.weight == Vec3::ONE);
        // Back out along the refracted ray: L/η² is invariant, so the factors cancel.
        let leaving = transmit(r.wi, TransportMode::Radiance);
        assert!((leaving.weight.x - 2.25).abs() < 1e-4);
        assert!(
            (leaving.wi - entering).length() < 1e-5,
            "the path retraces itself"
        );
        let as_bsdf = Bsdf::Dielectric(glass);
        assert_eq!(
            as_bsdf.eval(entering, r.wi, TransportMode::Radiance),
            Vec3::ZERO
        );
        assert_eq!(as_bsdf.pdf(entering, r.wi), 0.0);
        assert!(as_bsdf
            .sample(Vec3::X, 0.5, Vec2::ZERO, TransportMode::Radiance)
            .is_none());
    }
}
