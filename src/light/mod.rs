//! Light sources: emissive triangles, point and spot lights, and the light set chosen by power.
//!
//! Two queries serve the two directions of transport:
//! - toward a reference point (next-event estimation, shadow rays): [`Light::sample_li`] draws a
//!   point on the light and returns the incident radiance `Le(p → x)` with the solid-angle density
//!   at x, `p_ω = d² / (|cos θ_light| A)` for a uniformly sampled triangle of area A
//!   (`I(−wi)/d²` with a unit discrete pdf for point and spot lights); [`Light::pdf_li`] gives
//!   that density for a BSDF-sampled ray that hit the light, for multiple importance sampling;
//! - away from the light (light paths that deposit VPLs): [`Light::sample_emission`] draws a point
//!   and a direction, with weight `Le |cos θ| / (p_A p_ω)`, the flux-like throughput of the first
//!   vertex, whose expectation is the light's power [`Light::power`].
//!
//! Decisions: an area light is one emissive triangle, emitting `Le` on the side of its geometric
//! normal only (one-sided, as the scene specification demands), sampled uniformly by area (solid
//! angle sampling of triangles was left out: uniform area is exact in expectation and what the
//! VPL emitter vertices need). Emission is cosine-weighted, so the area-light weight is the
//! constant `π Le A`. Point and spot lights are deltas in position; the spot light has pbrt-v4's
//! smoothstep falloff. Light choice (in [`LightSet`]) is never included in these densities.

use glam::{Vec2, Vec3};

mod area;
mod point;
mod set;
mod spot;

pub use area::AreaLight;
pub use point::PointLight;
pub use set::LightSet;
pub use spot::SpotLight;

/// A point light as declared in a scene file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLightDesc {
    /// Position.
    pub position: Vec3,
    /// Radiant intensity (W/sr per channel), the same in every direction.
    pub intensity: Vec3,
}

/// A spot light as declared in a scene file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLightDesc {
    /// Position.
    pub position: Vec3,
    /// Point the spot is aimed at.
    pub target: Vec3,
    /// Radiant intensity on the axis.
    pub intensity: Vec3,
    /// Half-angle of the cone, in degrees: no light outside it.
    pub cone_angle_degrees: f32,
    /// Half-angle where the smooth falloff to zero starts, in degrees (≤ cone angle).
    pub falloff_start_degrees: f32,
}

/// A point on a light seen from a reference point, for next-event estimation.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Point on the light.
    pub p: Vec3,
    /// The light surface's normal at `p`; zero for point and spot lights.
    pub n: Vec3,
    /// Unit direction from the reference point toward `p`.
    pub wi: Vec3,
    /// Distance from the reference point to `p`.
    pub dist: f32,
    /// `Le(p → reference)` for area lights; `I(−wi)/dist²` for point and spot lights.
    pub value: Vec3,
    /// Solid-angle density at the reference point (area lights, light choice not included); 1
    /// for delta lights.
    pub pdf: f32,
    /// True for point and spot lights (no BSDF-sampled ray can hit them).
    pub delta: bool,
}

/// The first vertex of a light path: a point on the light and a direction leaving it.
#[derive(Clone, Copy, Debug)]
pub struct EmissionSample {
    /// Point on the light.
    pub p: Vec3,
    /// Light surface normal at `p` (zero for point and spot lights).
    pub n: Vec3,
    /// Unit emission direction.
    pub dir: Vec3,
    /// `Le |cos θ| / (pdf_pos pdf_dir)` for area lights, `I(dir)/pdf_dir` for point and spot
    /// lights: the flux carried by the path's first vertex (light choice not included). Its
    /// expectation is [`Light::power`].
    pub weight: Vec3,
    /// Area density of `p` (1 for point and spot lights).
    pub pdf_pos: f32,
    /// Solid-angle density of `dir`.
    pub pdf_dir: f32,
    /// `Le(p, dir)` for area lights, `I(dir)` for point and spot lights.
    pub le: Vec3,
}

/// A light source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// One emissive triangle.
    Area(AreaLight),
    /// Isotropic point light.
    Point(PointLight),
    /// Spot light with smooth falloff.
    Spot(SpotLight),
}

impl Light {
    /// A point on the light as seen from `reference`; `None` when it contributes nothing there
    /// (the reference lies behind a one-sided emitter, or on the light itself). Always inlined:
    /// out of line, the path tracer called its baseline x86-64 build from the AVX2 code (7 % of
    /// `path`'s samples ran there; inlined, 0.9 % fewer instructions: docs/performance.md,
    /// "Fifteenth round").
    #[inline(always)]
    pub fn sample_li(&self, reference: Vec3, u: Vec2) -> Option<LightSample> {
        match self {
            Light::Area(l) => l.sample_li(reference, u),
            Light::Point(l) => l.sample_li(reference),
            Light::Spot(l) => l.sample_li(reference),
        }
    }

    /// Solid-angle density at `reference` with which [`Light::sample_li`] yields the point `p` on
    /// this light (hit by a BSDF-sampled ray); 0 for delta lights and from behind.
    #[inline]
    pub fn pdf_li(&self, reference: Vec3, p: Vec3) -> f32 {
        match self {
            Light::Area(l) => l.pdf_li(reference, p),
            Light::Point(_) | Light::Spot(_) => 0.0,
        }
    }

    /// Radiance leaving the light at `p` in direction `w`: `Le` on the emitting side, 0 on the
    /// back and for delta lights.
    pub fn radiance(&self, p: Vec3, w: Vec3) -> Vec3 {
        match self {
            Light::Area(l) => l.radiance(p, w),
            Light::Point(_) | Light::Spot(_) => Vec3::ZERO,
        }
    }

    /// First vertex of a light path (cosine-weighted direction for area lights).
    pub fn sample_emission(&self, u_pos: Vec2, u_dir: Vec2) -> Option<EmissionSample> {
        match self {
            Light::Area(l) => l.sample_emission(u_pos, u_dir),
            Light::Point(l) => Some(l.sample_emission(u_dir)),
            Light::Spot(l) => Some(l.sample_emission(u_dir)),
        }
    }

    /// Emitted power (flux): `π Le A` for an area light, `4π I` for a point light,
    /// `2π I (1 − (cos θ_start + cos θ_cone)/2)` for a spot light.
    pub fn power(&self) -> Vec3 {
        match self {
            Light::Area(l) => l.power(),
            Light::Point(l) => l.power(),
            Light::Spot(l) => l.power(),
        }
    }

    /// What leaves `p` toward direction `w` (unit): radiance L_e for an area light (zero behind
    /// it), radiant intensity I(w) for point and spot lights. This is the "emission BSDF" of a
    /// VPL that sits on the light.
    #[inline]
    pub fn emitted_toward(&self, p: Vec3, w: Vec3) -> Vec3 {
        match self {
            Light::Area(l) => l.radiance(p, w),
            Light::Point(l) => l.intensity,
            Light::Spot(l) => l.intensity_toward(w),
        }
    }

    /// True for lights that are a delta in position (point, spot).
    #[inline]
    pub fn is_delta(&self) -> bool {
        !matches!(self, Light::Area(_))
    }
}

/// Checks that a light description's vector is finite (and, for intensities, non-negative).
fn check_vector(what: &str, v: Vec3, non_negative: bool) -> Result<(), String> {
    if !v.is_finite() {
        return Err(format!("{what} must be finite, got {v}"));
    }
    if non_negative && v.min_element() < 0.0 {
        return Err(format!("{what} must not be negative, got {v}"));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
