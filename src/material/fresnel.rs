//! Fresnel reflectance of a smooth dielectric interface and Snell refraction, in the local
//! frame (normal +z).
//!
//! Unpolarised reflectance (Born & Wolf; pbrt-v4 §9.3), with `η = η_t/η_i` the relative index
//! across the interface seen from the incident side:
//! `r∥ = (η cos θi − cos θt)/(η cos θi + cos θt)`, `r⊥ = (cos θi − η cos θt)/(cos θi + η cos θt)`,
//! `F = (r∥² + r⊥²)/2`, with `sin θt = sin θi/η`; total internal reflection (`F = 1`) when
//! `sin θt ≥ 1`.

use glam::Vec3;

/// Fresnel reflectance for incidence cosine `cos_i` (≥ 0, on the incident side) and relative
/// index `eta = η_t/η_i`. Returns 1 under total internal reflection.
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    match cos_transmitted(cos_i, eta) {
        None => 1.0,
        Some(cos_t) => {
            let r_parallel = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
            let r_perpendicular = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
            let f = 0.5 * (r_parallel * r_parallel + r_perpendicular * r_perpendicular);
            // cos_i = cos_t = 0 (grazing, eta = 1) gives 0/0: the interface then reflects fully.
            if f.is_finite() {
                f.min(1.0)
            } else {
                1.0
            }
        }
    }
}

/// `cos θt` from Snell's law `sin θt = sin θi / η`, or `None` under total internal reflection.
pub fn cos_transmitted(cos_i: f32, eta: f32) -> Option<f32> {
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        None
    } else {
        Some((1.0 - sin2_t).sqrt())
    }
}

/// Refracted direction of `wo` (pointing away from the surface, on either side) through the
/// interface with normal +z, where `eta = η_t/η_i` as seen from the side of `wo`:
/// `wt = −wo/η + (cos θi/η − cos θt)·n_side`, `n_side = ±z` on the side of `wo`. `None` under
/// total internal reflection.
pub fn refract_local(wo: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = wo.z.abs();
    let cos_t = cos_transmitted(cos_i, eta)?;
    let side = wo.z.signum();
    Some(Vec3::new(-wo.x / eta, -wo.y / eta, -side * cos_t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_incidence_reflectance_is_squared_index_contrast() {
        // F(0) = ((η − 1)/(η + 1))², the same from both sides.
        for eta in [1.2f32, 1.5, 2.4] {
            let expected = ((eta - 1.0) / (eta + 1.0)).powi(2);
            assert!((fresnel_dielectric(1.0, eta) - expected).abs() < 1e-6);
            assert!((fresnel_dielectric(1.0, 1.0 / eta) - expected).abs() < 1e-6);
        }
        assert_eq!(fresnel_dielectric(1.0, 1.0), 0.0);
    }

    #[test]
    fn reflectance_is_the_same_seen_from_either_side() {
        // Stokes relations: F(θi, η) = F(θt, 1/η).
        let eta = 1.5f32;
        for k in 0..50 {
            let cos_i = 0.02 + 0.98 * k as f32 / 49.0;
            let cos_t = cos_transmitted(cos_i, eta).unwrap();
            let a = fresnel_dielectric(cos_i, eta);
            let b = fresnel_dielectric(cos_t, 1.0 / eta);
            assert!((a - b).abs() < 2e-5, "{cos_i}: {a} vs {b}");
        }
    }

    #[test]
    fn refraction_obeys_snell_and_is_reversible() {
        let eta = 1.5f32;
        let wo = Vec3::new(0.5, -0.3, 0.6).normalize();
        let wt = refract_local(wo, eta).unwrap();
        assert!((wt.length() - 1.0).abs() < 1e-5 && wt.z < 0.0);
        let sin_i = (1.0 - wo.z * wo.z).sqrt();
        let sin_t = (1.0 - wt.z * wt.z).sqrt();
        assert!((sin_i - eta * sin_t).abs() < 1e-5);
        let back = refract_local(wt, 1.0 / eta).unwrap();
        assert!((back - wo).length() < 1e-5);
    }

    #[test]
    fn total_internal_reflection_above_critical_angle() {
        let eta = 1.0 / 1.5f32;
        let sin_critical = eta; // sin θc = η_t/η_i
        let cos_c = (1.0 - sin_critical * sin_critical).sqrt();
        assert_eq!(fresnel_dielectric(cos_c - 1e-3, eta), 1.0);
        assert!(refract_local(
            Vec3::new((1.0 - (cos_c - 1e-3f32).powi(2)).sqrt(), 0.0, cos_c - 1e-3),
            eta
        )
        .is_none());
        assert!(fresnel_dielectric(cos_c + 1e-2, eta) < 1.0);
    }
}
