//! All lights of a scene and the discrete distribution that chooses among them by power.
//!
//! Choice probability `P(j) = Φ̄_j / Σ_k Φ̄_k` with `Φ̄` the channel mean of the light's power (as
//! pbrt-v4's power light sampler averages over wavelengths). The mean rather than luminance
//! because a light path carries all three channels: with luminance a saturated blue light would
//! be chosen rarely (0.07 of its weight) and its paths would carry huge blue flux; with the mean
//! every channel's flux-per-path stays within a factor 3 of the total.

use super::{AreaLight, Light, PointLight, PointLightDesc, SpotLight, SpotLightDesc};
use crate::sampling::Distribution1D;
use glam::Vec3;

/// The scene's lights with their power distribution.
#[derive(Clone, Debug)]
pub struct LightSet {
    lights: Vec<Light>,
    distribution: Distribution1D,
    /// Light index of each triangle, `NO_LIGHT` for non-emitters.
    triangle_light: Vec<u32>,
}

const NO_LIGHT: u32 = u32::MAX;

impl LightSet {
    /// One [`AreaLight`] per triangle whose emission is positive in some channel (degenerate
    /// emissive triangles emit nothing and are skipped), then the point and spot lights in order.
    /// `Err` for out-of-range indices, non-finite or negative emission, invalid light
    /// descriptions, or a scene in which nothing emits.
    pub fn new(
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        triangle_emission: impl Fn(usize) -> Vec3,
        points: &[PointLightDesc],
        spots: &[SpotLightDesc],
    ) -> Result<LightSet, String> {
        let mut lights = Vec::new();
        let mut triangle_light = vec![NO_LIGHT; triangles.len()];
        for (t, tri) in triangles.iter().enumerate() {
            let le = triangle_emission(t);
            if !le.is_finite() || le.min_element() < 0.0 {
                return Err(format!(
                    "triangle {t}: emission must be finite and non-negative, got {le}"
                ));
            }
            if le.max_element() <= 0.0 {
                continue;
            }
            let mut vertices = [Vec3::ZERO; 3];
            for (v, &index) in vertices.iter_mut().zip(tri) {
                *v = *positions.get(index as usize).ok_or_else(|| {
                    format!(
                        "triangle {t}: vertex index {index} out of range ({} vertices)",
                        positions.len()
                    )
                })?;
            }
            if let Some(light) = AreaLight::new(vertices, le) {
                triangle_light[t] = lights.len() as u32;
                lights.push(Light::Area(light));
            }
        }
        for (i, p) in points.iter().enumerate() {
            lights.push(Light::Point(
                PointLight::new(p).map_err(|e| format!("point light {i}: {e}"))?,
            ));
        }
        for (i, s) in spots.iter().enumerate() {
            lights.push(Light::Spot(
                SpotLight::new(s).map_err(|e| format!("spot light {i}: {e}"))?,
            ));
        }
        if lights.len() >= NO_LIGHT as usize {
            return Err(format!(
                "{} lights: more than radiant indexes",
                lights.len()
            ));
        }
        let weights: Vec<f64> = lights.iter().map(|l| selection_weight(l.power())).collect();
        let distribution = Distribution1D::new(&weights).ok_or_else(|| {
            if lights.is_empty() {
                "the scene has no emitter: no material with Ke > 0 (on a non-degenerate \
                 triangle) and no point or spot light"
                    .to_string()
            } else {
                format!("the scene's {} lights all have zero power", lights.len())
            }
        })?;
        Ok(LightSet {
            lights,
            distribution,
            triangle_light,
        })
    }

    /// Every light, area lights first (in triangle order), then point, then spot lights.
    #[inline]
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// A light chosen by power: `(index, pmf, u remapped to [0,1) within the choice)`. `None`
    /// only for an empty set, which [`LightSet::new`] never builds.
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32, f32)> {
        if self.lights.is_empty() {
            return None;
        }
        Some(self.distribution.sample(u))
    }

    /// Probability that [`LightSet::sample`] picks light `index` (0 out of range).
    #[inline]
    pub fn pmf(&self, index: usize) -> f32 {
        self.distribution.pmf(index)
    }

    /// The area light made from triangle `triangle`, if it emits.
    #[inline]
    pub fn light_of_triangle(&self, triangle: u32) -> Option<usize> {
        match self.triangle_light.get(triangle as usize) {
            Some(&l) if l != NO_LIGHT => Some(l as usize),
            _ => None,
        }
    }

    /// Σ power of all lights.
    pub fn total_power(&self) -> Vec3 {
        self.lights.iter().map(Light::power).sum()
    }
}

/// The scalar a light is chosen by: the channel mean of its power (module doc says why).
fn selection_weight(power: Vec3) -> f64 {
    (power.x as f64 + power.y as f64 + power.z as f64) / 3.0
}
