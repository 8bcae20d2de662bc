//! Spot light: a point light whose intensity falls off smoothly inside a cone (pbrt-v4):
//!
//! `I(w) = I₀ · smoothstep(cos θ_cone, cos θ_start, cos θ)`, θ the angle between w and the axis,
//! `smoothstep(a, b, x) = t²(3 − 2t)`, `t = clamp((x − a)/(b − a), 0, 1)` (a step when a = b).
//!
//! Power: `∫ I dω = 2π I₀ [(1 − cos θ_start) + (cos θ_start − cos θ_cone)/2]`
//! `= 2π I₀ (1 − (cos θ_start + cos θ_cone)/2)`, since the smoothstep ramp averages ½ over its
//! width (it is point-symmetric about its midpoint). Emission samples the cone uniformly in solid
//! angle (density `1/(2π(1 − cos θ_cone))`), weight `I(w)/pdf`.

use super::point::delta_light_sample;
use super::{check_vector, EmissionSample, LightSample, SpotLightDesc};
use crate::geometry::Frame;
use crate::sampling::warp::square_to_uniform_cone;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Spot light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    /// Position.
    pub position: Vec3,
    /// Frame whose z axis is the unit spot axis.
    pub frame: Frame,
    /// Intensity on the axis, I₀.
    pub intensity: Vec3,
    /// cos θ_cone: no light beyond.
    pub cos_cone: f32,
    /// cos θ_start: full intensity within.
    pub cos_falloff_start: f32,
}

impl SpotLight {
    /// Validated spot light: finite position and target (distinct), finite non-negative
    /// intensity, 0 < cone angle ≤ 180°, 0 ≤ falloff start ≤ cone angle.
    pub fn new(desc: &SpotLightDesc) -> Result<SpotLight, String> {
        check_vector("spot light position", desc.position, false)?;
        check_vector("spot light target", desc.target, false)?;
        check_vector("spot light intensity", desc.intensity, true)?;
        let axis = desc.target - desc.position;
        if !(axis.length_squared() > 0.0 && axis.length_squared().is_finite()) {
            return Err("spot light target must differ from its position".into());
        }
        let (cone, start) = (desc.cone_angle_degrees, desc.falloff_start_degrees);
        if !(cone > 0.0 && cone <= 180.0) {
            return Err(format!(
                "spot light cone angle must be in (0, 180] degrees, got {cone}"
            ));
        }
        if !(start >= 0.0 && start <= cone) {
            return Err(format!(
                "spot light falloff start must be in [0, cone angle = {cone}] degrees, got {start}"
            ));
        }
        Ok(SpotLight {
            position: desc.position,
            frame: Frame::from_normal(axis.normalize()),
            intensity: desc.intensity,
            cos_cone: cone.to_radians().cos(),
            cos_falloff_start: start.to_radians().cos(),
        })
    }

    /// `I(w)` for a unit world direction `w` leaving the light.
    #[inline]
    pub fn intensity_toward(&self, w: Vec3) -> Vec3 {
        self.intensity * self.falloff(self.frame.n.dot(w))
    }

    /// `smoothstep(cos θ_cone, cos θ_start, cos θ)`.
    #[inline]
    fn falloff(&self, cos_theta: f32) -> f32 {
        let (a, b) = (self.cos_cone, self.cos_falloff_start);
        if cos_theta < a {
            return 0.0;
        }
        if b <= a || cos_theta >= b {
            return 1.0;
        }
        let t = (cos_theta - a) / (b - a);
        t * t * (3.0 - 2.0 * t)
    }

    /// `I(−wi)/d²` toward `reference` (zero outside the cone); `None` at the light's position.
    pub fn sample_li(&self, reference: Vec3) -> Option<LightSample> {
        delta_light_sample(self.position, reference, |w| self.intensity_toward(w))
    }

    /// Uniform direction in the cone; weight `I(dir)/pdf_dir`.
    pub fn sample_emission(&self, u_dir: Vec2) -> EmissionSample {
        let dir = self
            .frame
            .to_world(square_to_uniform_cone(u_dir, self.cos_cone))
            .normalize();
        let pdf_dir = 1.0 / (2.0 * PI * (1.0 - self.cos_cone));
        let le = self.intensity_toward(dir);
        EmissionSample {
            p: self.position,
            n: Vec3::ZERO,
            dir,
            weight: le / pdf_dir,
            pdf_pos: 1.0,
            pdf_dir,
            le,
        }
    }

    /// `2π I₀ (1 − (cos θ_start + cos θ_cone)/2)`.
    pub fn power(&self) -> Vec3 {
        2.0 * PI * self.intensity * (1.0 - 0.5 * (self.cos_falloff_start + self.cos_cone))
    }
}
