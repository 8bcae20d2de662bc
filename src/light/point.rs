//! Isotropic point light of radiant intensity I (W/sr): irradiance `I cos θ / d²` at distance d,
//! power `4π I`. A delta in position: found only by sampling it, never by a ray.

use super::{check_vector, EmissionSample, LightSample, PointLightDesc};
use crate::sampling::warp::square_to_uniform_sphere;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Point light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Position.
    pub position: Vec3,
    /// Radiant intensity, every direction.
    pub intensity: Vec3,
}

impl PointLight {
    /// Validated point light (finite position, finite non-negative intensity).
    pub fn new(desc: &PointLightDesc) -> Result<PointLight, String> {
        check_vector("point light position", desc.position, false)?;
        check_vector("point light intensity", desc.intensity, true)?;
        Ok(PointLight {
            position: desc.position,
            intensity: desc.intensity,
        })
    }

    /// `I / d²` toward `reference`; `None` at the light's own position.
    pub fn sample_li(&self, reference: Vec3) -> Option<LightSample> {
        delta_light_sample(self.position, reference, |_| self.intensity)
    }

    /// Uniform direction on the sphere: `pdf_dir = 1/(4π)`, weight `4π I`.
    pub fn sample_emission(&self, u_dir: Vec2) -> EmissionSample {
        let pdf_dir = 0.25 / PI;
        EmissionSample {
            p: self.position,
            n: Vec3::ZERO,
            dir: square_to_uniform_sphere(u_dir),
            weight: self.intensity / pdf_dir,
            pdf_pos: 1.0,
            pdf_dir,
            le: self.intensity,
        }
    }

    /// `4π I`.
    pub fn power(&self) -> Vec3 {
        4.0 * PI * self.intensity
    }
}

/// The [`LightSample`] of a light at `position` with intensity `intensity(w)` in the emitted
/// direction w: value `I(−wi)/d²`, unit discrete pdf. `None` at zero or non-finite distance.
pub(super) fn delta_light_sample(
    position: Vec3,
    reference: Vec3,
    intensity: impl Fn(Vec3) -> Vec3,
) -> Option<LightSample> {
    let to_light = position - reference;
    let dist2 = to_light.length_squared();
    if !(dist2 > 0.0 && dist2.is_finite()) {
        return None;
    }
    let dist = dist2.sqrt();
    let wi = to_light / dist;
    Some(LightSample {
        p: position,
        n: Vec3::ZERO,
        wi,
        dist,
        value: intensity(-wi) / dist2,
        pdf: 1.0,
        delta: true,
    })
}
