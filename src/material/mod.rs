//! Materials: a BSDF plus emitted radiance, built from MTL parameters.
//!
//! (Contract for the implementation; see the helper brief in the commit that adds the BSDFs.)

use glam::Vec3;

/// The MTL statements radiant understands, as read from a file, before any validation of their
/// physical meaning. Produced by the scene loader, consumed by [`Material::from_params`].
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialParams {
    /// `newmtl` name.
    pub name: String,
    /// `Kd`: diffuse albedo.
    pub kd: Vec3,
    /// `Ks`: specular (glossy or mirror) albedo.
    pub ks: Vec3,
    /// `Ns`: Phong exponent.
    pub ns: f32,
    /// `Ke`: emitted radiance.
    pub ke: Vec3,
    /// `Ni`: index of refraction.
    pub ni: f32,
    /// `illum`: illumination model (3 and 5 mirror, 7 dielectric, others diffuse/glossy).
    pub illum: u32,
}

impl Default for MaterialParams {
    fn default() -> Self {
        MaterialParams {
            name: String::new(),
            kd: Vec3::splat(0.8),
            ks: Vec3::ZERO,
            ns: 1.0,
            ke: Vec3::ZERO,
            ni: 1.5,
            illum: 2,
        }
    }
}
