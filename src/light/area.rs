//! One emissive triangle as an area light: `Le` leaves the side of the geometric normal
//! `n = normalize((p1 − p0) × (p2 − p0))` only.
//!
//! Sampling toward a reference point x: uniform by area (density 1/A), converted to solid angle
//! at x, `p_ω = d² / (cos θ_light A)` with `cos θ_light = n · (x − p)/d`; zero (or `None`) when x
//! is behind the emitting side or on the triangle's plane, where the conversion is singular.
//! Emission: uniform point, cosine-weighted direction about n, so `weight = Le cos θ / ((1/A)
//! (cos θ/π)) = π Le A`, the power.

use super::{EmissionSample, LightSample};
use crate::geometry::Frame;
use crate::sampling::warp::{square_to_cosine_hemisphere, square_to_uniform_triangle};
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// An emissive triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaLight {
    /// Vertices in the order that defines the emitting side.
    pub vertices: [Vec3; 3],
    /// Unit geometric normal, the emitting side.
    pub normal: Vec3,
    /// Area.
    pub area: f32,
    /// Emitted radiance.
    pub le: Vec3,
}

impl AreaLight {
    /// Light for triangle `vertices` emitting `le`; `None` for a degenerate (zero-area or
    /// non-finite) triangle, which can emit nothing.
    pub fn new(vertices: [Vec3; 3], le: Vec3) -> Option<AreaLight> {
        let [p0, p1, p2] = vertices;
        let cross = (p1 - p0).cross(p2 - p0);
        let double_area = cross.length();
        if !(double_area > 0.0 && double_area.is_finite()) {
            return None;
        }
        Some(AreaLight {
            vertices,
            normal: cross / double_area,
            area: 0.5 * double_area,
            le,
        })
    }

    /// Uniform point on the triangle.
    #[inline]
    fn point(&self, u: Vec2) -> Vec3 {
        let b = square_to_uniform_triangle(u);
        let [p0, p1, p2] = self.vertices;
        b.x * p0 + b.y * p1 + (1.0 - b.x - b.y) * p2
    }

    /// `d² / (cos θ_light A)` for the segment reference → p, with the unit direction and the
    /// distance; `None` behind the emitting side, at grazing angles or at zero distance.
    #[inline]
    fn solid_angle_density(&self, reference: Vec3, p: Vec3) -> Option<(f32, Vec3, f32)> {
        let to_light = p - reference;
        let dist2 = to_light.length_squared();
        if !(dist2 > 0.0 && dist2.is_finite()) {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = to_light / dist;
        let cos_light = -self.normal.dot(wi);
        if cos_light <= 0.0 {
            return None;
        }
        let pdf = dist2 / (cos_light * self.area);
        pdf.is_finite().then_some((pdf, wi, dist))
    }

    /// See [`super::Light::sample_li`] (inlined into it, as it is into the integrators).
    #[inline(always)]
    pub fn sample_li(&self, reference: Vec3, u: Vec2) -> Option<LightSample> {
        let p = self.point(u);
        let (pdf, wi, dist) = self.solid_angle_density(reference, p)?;
        Some(LightSample {
            p,
            n: self.normal,
            wi,
            dist,
            value: self.le,
            pdf,
            delta: false,
        })
    }

    /// See [`super::Light::pdf_li`].
    #[inline]
    pub fn pdf_li(&self, reference: Vec3, p: Vec3) -> f32 {
        self.solid_angle_density(reference, p)
            .map_or(0.0, |(pdf, _, _)| pdf)
    }

    /// `Le` when `w` leaves the emitting side, else 0 (the position is irrelevant: uniform `Le`).
    pub fn radiance(&self, _p: Vec3, w: Vec3) -> Vec3 {
        if self.normal.dot(w) > 0.0 {
            self.le
        } else {
            Vec3::ZERO
        }
    }

    /// See [`super::Light::sample_emission`].
    pub fn sample_emission(&self, u_pos: Vec2, u_dir: Vec2) -> Option<EmissionSample> {
        let local = square_to_cosine_hemisphere(u_dir);
        if local.z <= 0.0 {
            return None;
        }
        let pdf_pos = 1.0 / self.area;
        let pdf_dir = local.z * FRAC_1_PI;
        Some(EmissionSample {
            p: self.point(u_pos),
            n: self.normal,
            dir: Frame::from_normal(self.normal).to_world(local).normalize(),
            weight: self.le * (local.z / (pdf_pos * pdf_dir)),
            pdf_pos,
            pdf_dir,
            le: self.le,
        })
    }

    /// `π Le A`: Lambertian emission of one side.
    pub fn power(&self) -> Vec3 {
        PI * self.le * self.area
    }
}
