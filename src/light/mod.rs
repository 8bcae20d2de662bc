//! Light sources: emissive triangles, point and spot lights, and the light set chosen by power.

use glam::Vec3;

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
