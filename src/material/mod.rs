//! Materials: a BSDF plus emitted radiance, built from MTL parameters.
//!
//! A BSDF `f_s(wo, wi)` is evaluated in the local shading frame (z = the shading normal as
//! stored, not flipped toward the viewer); `wo` and `wi` point away from the surface and each BSDF
//! handles the two sides itself. Reflected radiance is `L_o = ∫ f_s(wo, wi) L_i(wi) |cos θi| dωi`.
//!
//! MTL mapping ([`Material::from_params`], a table of every `illum`): `Kd` diffuse albedo
//! ([`Diffuse`]); `Ks > 0` with `Ns` adds an energy-conserving normalised modified Phong lobe
//! ([`Glossy`]); `illum 3`/`5`/`8` a perfect mirror tinted by `Ks` ([`Mirror`]); `illum 6`/`7` a
//! smooth dielectric of index `Ni` ([`Dielectric`]); texture maps multiply Kd, Ks and Ns
//! ([`MaterialMaps`], [`Material::bsdf_at`]); `Ke` emitted radiance (the light module makes each emissive triangle a
//! one-sided area light).
//!
//! Decisions, and why:
//! - Diffuse, glossy and mirror are two-sided (a configuration with `wo.z < 0` is mirrored onto
//!   the upper side) and reflect only when `wo` and `wi` are on the same side: OBJ walls are
//!   single sheets whose normals are not oriented consistently.
//! - One `sample` returns a full [`BsdfSample`] whose `pdf` is the mixture density over all
//!   non-delta lobes (what MIS needs); delta lobes report their discrete selection probability.
//! - Energy: Kd + Ks ≤ 1 per channel. Negative or non-finite values are errors; a sum slightly
//!   above 1 (≤ 1 + [`ENERGY_RESCALE_TOLERANCE`], typical exporter rounding) is rescaled per
//!   channel keeping the Kd:Ks ratio, with a note for the loader to print; larger sums are errors.
//! - Transport mode only matters for refraction (radiance scaled by 1/η², importance not).
//!   Diffuse and Phong are symmetric, so light paths (VPLs) use the same `eval`.
//!
//! Left out deliberately: textured emission and bump maps, Fresnel on mirrors and on the Phong lobe, rough dielectrics,
//! coloured glass (`Tf`), and the shading-normal correction of importance transport (a
//! geometric matter for the integrator, which knows both normals).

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
    /// Texture maps (`map_Kd`, `map_Ks`, `map_Ns`, `map_d`), none by default.
    pub maps: MaterialMaps,
}

/// The texture maps of a material; each multiplies the value it belongs to.
///
/// - `kd`: Kd (diffuse albedo) ⊙ texture colour; `ks`: Ks (glossy or mirror tint) ⊙ texture
///   colour; `ns`: Ns × the map's scalar. Texture values are clamped to [0, 1], so a textured
///   material conserves energy whenever the untextured one does.
/// - `cutout`: an alpha cut-out (`map_d`, glTF alpha MASK/BLEND): where the opacity is below the
///   cutoff the surface does not exist for any ray (handled where rays are traced, in
///   [`crate::scene::Scene::intersect`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MaterialMaps {
    /// Diffuse albedo map.
    pub kd: Option<TextureMap>,
    /// Specular albedo (or mirror tint) map.
    pub ks: Option<TextureMap>,
    /// Phong exponent map (a factor on Ns).
    pub ns: Option<TextureMap>,
    /// Opacity for cut-outs.
    pub cutout: Option<Cutout>,
}

/// An alpha cut-out: the surface exists where `factor × map(uv) ≥ cutoff`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cutout {
    /// The opacity map.
    pub map: TextureMap,
    /// A constant factor on the map's value (glTF's base colour alpha; 1 for MTL).
    pub factor: f32,
    /// The opacity below which the surface is cut away (0.5 for MTL; glTF's `alphaCutoff`).
    pub cutoff: f32,
}

impl Cutout {
    /// True when the surface is present at `uv`.
    pub fn opaque_at(&self, textures: &[Texture], uv: Vec2) -> bool {
        self.factor * self.map.scalar(textures, uv) >= self.cutoff
    }
}

impl MaterialMaps {
    /// True when some map changes the BSDF (cut-outs do not).
    #[inline]
    pub fn changes_bsdf(&self) -> bool {
        self.kd.is_some() || self.ks.is_some() || self.ns.is_some()
    }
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
            maps: MaterialMaps::default(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// BSDFs
// ---------------------------------------------------------------------------------------------

mod dielectric;
mod diffuse;
pub mod fresnel;
mod glossy;
pub mod lobes;
mod mirror;
#[cfg(test)]
pub(crate) mod test_support;
#[cfg(test)]
mod tests;

pub use dielectric::Dielectric;
pub use diffuse::Diffuse;
pub(crate) use glossy::power_by_logarithm;
pub use glossy::Glossy;
pub use lobes::{LobeSample, LobeSplit};
pub use mirror::Mirror;

use crate::texture::{Texture, TextureMap};
use glam::Vec2;

/// Which quantity a path carries, for the (few) BSDFs that are not symmetric.
///
/// `Radiance`: camera paths (gather radiance toward the eye). `Importance`: light paths (carry
/// flux, e.g. to deposit VPLs). Only refraction differs: radiance is compressed by (η_i/η_t)² when
/// it crosses into a denser medium, importance is not (Veach's thesis §5.2; pbrt's convention).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransportMode {
    /// Camera paths carrying radiance.
    Radiance,
    /// Light paths carrying importance/flux.
    Importance,
}

/// One direction drawn from a BSDF.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// Sampled incident direction, local frame, unit length.
    pub wi: Vec3,
    /// Throughput `f·|cos θi| / pdf`; for a delta lobe its throughput divided by its selection
    /// probability.
    pub weight: Vec3,
    /// Solid-angle density of `wi` over all non-delta lobes including lobe selection (equal to
    /// [`Bsdf::pdf`]); for a delta lobe, the discrete probability of choosing that lobe.
    pub pdf: f32,
    /// True when `wi` came from a delta lobe (mirror, glass): `eval` and `pdf` know nothing of it.
    pub delta: bool,
}

/// The inputs of [`Bsdf::sample`] a BSDF actually reads ([`Bsdf::sample_inputs`]); the others
/// may be any value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleInputs {
    /// `u_lobe`, the lobe choice.
    pub lobe: bool,
    /// `u`, the 2-D direction within the lobe.
    pub direction: bool,
}

/// The scattering function of a material. One variant per file of this module.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    /// Lambertian reflection, both sides.
    Diffuse(Diffuse),
    /// Lambertian plus normalised modified Phong, both sides.
    Glossy(Glossy),
    /// Perfect mirror tinted by Ks, both sides.
    Mirror(Mirror),
    /// Smooth dielectric interface (Fresnel reflection and refraction).
    Dielectric(Dielectric),
}

/// A surface material: its BSDF and the radiance it emits (along the geometric normal only).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// `newmtl` name, for messages.
    pub name: String,
    /// How the surface scatters.
    pub bsdf: Bsdf,
    /// Emitted radiance `Ke` (zero for non-emitters).
    pub emission: Vec3,
    /// Texture maps; [`Material::bsdf_at`] applies them.
    pub maps: MaterialMaps,
}

/// Largest `Ns` accepted. Far beyond any mirror-like lobe a scene needs; above it the lobe is
/// narrower than f32 directions can resolve (1 − cos α ≈ 1/Ns reaches the f32 epsilon near 1e7),
/// so the limit is a numerical one, documented rather than silently clamped.
pub const MAX_PHONG_EXPONENT: f32 = 1.0e6;

/// Per-channel excess of Kd + Ks over 1 that is rescaled silently-with-a-note rather than
/// rejected: MTL files written by exporters often round to sums like 1.02. Beyond it the file
/// most likely means something else (e.g. unnormalised colours), and an error says so.
pub const ENERGY_RESCALE_TOLERANCE: f32 = 0.25;

fn check_colour(what: &str, c: Vec3, max: f32) -> Result<(), String> {
    if !c.is_finite() {
        return Err(format!("{what} must be finite, got {c}"));
    }
    if c.min_element() < 0.0 {
        return Err(format!("{what} must not be negative, got {c}"));
    }
    if c.max_element() > max {
        return Err(format!(
            "{what} must be at most {max} per channel (it is a reflectance), got {c}"
        ));
    }
    Ok(())
}

impl Material {
    /// Builds the material an MTL entry describes (mapping in the module doc of
    /// [`crate::material`] and below); `Err` says what is wrong, the loader adds file and line.
    ///
    /// Every MTL illumination model, and what radiant makes of it:
    ///
    /// | illum | MTL meaning | radiant |
    /// |---|---|---|
    /// | 0, 1 | colour; ambient + diffuse | Kd (and a Phong lobe if Ks > 0, as for 2: exporters write 1 with a Ks they mean) |
    /// | 2 | + highlight | [`Diffuse`] `Kd`, or [`Glossy`] `Kd`, `Ks`, `Ns` when Ks > 0 |
    /// | 3, 8 | + ray-traced reflection (8: reflection without ray tracing, the same in a ray tracer) | [`Mirror`] tinted by `Ks` (Kd ignored) |
    /// | 4, 9 | glass look by dissolve, with or without ray-traced reflection | as 2: radiant has no dissolve transparency (`d`, `Tr` are ignored); write 7 for glass |
    /// | 5 | Fresnel reflection | [`Mirror`] tinted by `Ks` (no Fresnel on mirrors) |
    /// | 6, 7 | refraction (6 without, 7 with Fresnel) | [`Dielectric`] of index `Ni` (colourless; Kd and Ks ignored) |
    /// | 10 | shadows on invisible surfaces | as 2 |
    ///
    /// Energy: Kd + Ks ≤ 1 per channel. A sum up to 1 + [`ENERGY_RESCALE_TOLERANCE`] is scaled
    /// down in that channel (ratio kept), a larger one is an error. See
    /// [`Material::from_params_with_note`] to learn whether that happened.
    pub fn from_params(p: &MaterialParams) -> Result<Material, String> {
        Self::from_params_with_note(p).map(|(m, _)| m)
    }

    /// As [`Material::from_params`], plus a note when Kd and Ks were rescaled for energy
    /// conservation, so the loader can report it.
    pub fn from_params_with_note(p: &MaterialParams) -> Result<(Material, Option<String>), String> {
        check_colour("Ke (emitted radiance)", p.ke, f32::MAX)?;
        let mut note = None;
        let bsdf = match p.illum {
            3 | 5 | 8 => {
                check_colour("Ks (mirror tint)", p.ks, 1.0)?;
                if p.ks.max_element() <= 0.0 {
                    return Err(format!(
                        "illum {} is a mirror tinted by Ks, but Ks is zero (a black mirror); \
                         set Ks, e.g. `Ks 0.9 0.9 0.9`",
                        p.illum
                    ));
                }
                Bsdf::Mirror(Mirror::new(p.ks))
            }
            6 | 7 => {
                if !(p.ni.is_finite() && p.ni > 0.0) {
                    return Err(format!(
                        "Ni (index of refraction) must be positive and finite, got {}",
                        p.ni
                    ));
                }
                Bsdf::Dielectric(Dielectric::new(p.ni))
            }
            0..=10 => {
                check_colour("Kd (diffuse albedo)", p.kd, 1.0)?;
                check_colour("Ks (specular albedo)", p.ks, 1.0)?;
                if p.ks.max_element() > 0.0 {
                    if !(p.ns.is_finite() && (0.0..=MAX_PHONG_EXPONENT).contains(&p.ns)) {
                        return Err(format!(
                            "Ns (Phong exponent) must be in [0, {MAX_PHONG_EXPONENT:e}], got {}",
                            p.ns
                        ));
                    }
                    let sum = p.kd + p.ks;
                    let worst = sum.max_element();
                    if worst > 1.0 + ENERGY_RESCALE_TOLERANCE {
                        return Err(format!(
                            "Kd + Ks = {sum} exceeds 1 (the surface would reflect more light than \
                             it receives); keep Kd + Ks ≤ 1 per channel"
                        ));
                    }
                    let (kd, ks) = if worst > 1.0 {
                        // Per channel, so a channel within budget keeps its exact values.
                        let scale = Vec3::ONE / sum.max(Vec3::ONE);
                        note = Some(format!(
                            "material '{}': Kd + Ks = {sum} exceeds 1; scaled by {scale} per \
                             channel for energy conservation",
                            p.name
                        ));
                        (p.kd * scale, p.ks * scale)
                    } else {
                        (p.kd, p.ks)
                    };
                    Bsdf::Glossy(Glossy::new(kd, ks, p.ns))
                } else {
                    Bsdf::Diffuse(Diffuse::new(p.kd))
                }
            }
            other => {
                return Err(format!(
                    "illum {other} is not an MTL illumination model (0 to 10; radiant uses 3/5/8 \
                     mirror, 6/7 glass, others diffuse or glossy)"
                ))
            }
        };
        Ok((
            Material {
                name: p.name.clone(),
                bsdf,
                emission: p.ke,
                maps: p.maps,
            },
            note,
        ))
    }

    /// The BSDF at texture coordinates `uv`: [`Material::bsdf`] with every map applied (Kd, Ks
    /// and Ns multiplied by their texture values). Untextured materials return `bsdf` itself.
    #[inline]
    pub fn bsdf_at(&self, uv: Vec2, textures: &[Texture]) -> Bsdf {
        // The untextured case inline (the integrators' AVX2 code would otherwise call the
        // baseline x86-64 build of this function at every vertex), the maps out of line.
        if !self.maps.changes_bsdf() {
            return self.bsdf;
        }
        self.textured_bsdf(uv, textures)
    }

    /// [`Material::bsdf_at`] for a material whose maps change its BSDF.
    #[inline(never)]
    fn textured_bsdf(&self, uv: Vec2, textures: &[Texture]) -> Bsdf {
        let m = &self.maps;
        let colour =
            |map: Option<TextureMap>, c: Vec3| map.map_or(c, |t| c * t.colour(textures, uv));
        match self.bsdf {
            Bsdf::Diffuse(d) => Bsdf::Diffuse(Diffuse::new(colour(m.kd, d.albedo))),
            Bsdf::Glossy(g) => {
                let ns = m.ns.map_or(g.exponent, |t| {
                    g.exponent * t.scalar(textures, uv).clamp(0.0, 1.0)
                });
                Bsdf::Glossy(Glossy::new(colour(m.kd, g.kd), colour(m.ks, g.ks), ns))
            }
            Bsdf::Mirror(r) => Bsdf::Mirror(Mirror::new(colour(m.ks, r.tint))),
            d @ Bsdf::Dielectric(_) => d,
        }
    }

    /// True when the material emits light (any channel of `Ke` positive).
    #[inline]
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

impl Bsdf {
    /// `f_s(wo, wi)` of the non-delta lobes (zero for mirror and glass). Local directions, both
    /// pointing away from the surface. The mode is accepted for symmetry with
    /// [`Bsdf::sample`]: every non-delta lobe here is reciprocal, so both modes agree.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> Vec3 {
        match self {
            Bsdf::Diffuse(b) => b.eval(wo, wi),
            Bsdf::Glossy(b) => b.eval(wo, wi),
            Bsdf::Mirror(_) | Bsdf::Dielectric(_) => Vec3::ZERO,
        }
    }

    /// Solid-angle density with which [`Bsdf::sample`] yields `wi` through its non-delta lobes,
    /// lobe selection included (zero for mirror and glass).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Bsdf::Diffuse(b) => b.pdf(wo, wi),
            Bsdf::Glossy(b) => b.pdf(wo, wi),
            Bsdf::Mirror(_) | Bsdf::Dielectric(_) => 0.0,
        }
    }

    /// Draws `wi` given `wo`: `u_lobe` chooses the lobe, `u` the direction within it. `None`
    /// when the drawn direction does not exist (below the surface for reflection, grazing `wo`).
    ///
    /// Always inlined: out of line it was compiled for baseline x86-64 even when called from the
    /// integrators' AVX2 code, and its sample came back through memory (docs/performance.md,
    /// "Thirteenth round").
    #[inline(always)]
    pub fn sample(
        &self,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        if !(wo.z != 0.0 && wo.is_finite()) {
            return None;
        }
        match self {
            Bsdf::Diffuse(b) => b.sample(wo, u),
            Bsdf::Glossy(b) => b.sample(wo, u_lobe, u),
            Bsdf::Mirror(b) => Some(b.sample(wo)),
            Bsdf::Dielectric(b) => b.sample(wo, u_lobe, mode),
        }
    }

    /// `(η_t/η_i)²` of the interface a sample from `wo` to `wi` crosses, 1 where `wi` stays on
    /// `wo`'s side: radiance-mode refraction divides the throughput by it (radiance is compressed
    /// into the denser medium and expands again on the way out, see [`TransportMode`]).
    #[inline]
    pub fn refraction_eta_squared(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Bsdf::Dielectric(b) if wo.z * wi.z < 0.0 => {
                let eta = b.relative_eta(wo);
                eta * eta
            }
            _ => 1.0,
        }
    }

    /// Which random numbers [`Bsdf::sample`] reads. A caller drawing its values lazily (the path
    /// tracer) draws only these; every value still has its own fixed sampler dimension, so the
    /// ones left undrawn shift nothing.
    #[inline]
    pub fn sample_inputs(&self) -> SampleInputs {
        let (lobe, direction) = match self {
            Bsdf::Diffuse(_) => (false, true),
            Bsdf::Glossy(_) => (true, true),
            Bsdf::Mirror(_) => (false, false),
            Bsdf::Dielectric(_) => (true, false),
        };
        SampleInputs { lobe, direction }
    }

    /// True when some lobe is a Dirac delta (mirror, glass).
    pub fn has_delta(&self) -> bool {
        matches!(self, Bsdf::Mirror(_) | Bsdf::Dielectric(_))
    }

    /// True when some lobe has a density (what VPL connections and next-event estimation use).
    #[inline]
    pub fn has_non_delta(&self) -> bool {
        matches!(self, Bsdf::Diffuse(_) | Bsdf::Glossy(_))
    }

    /// True when a non-diffuse, non-delta lobe is present: the renderer may skip glossy work on
    /// scenes without one.
    pub fn is_glossy(&self) -> bool {
        matches!(self, Bsdf::Glossy(_))
    }
}

/// Mirrors a configuration seen from below (`wo.z < 0`) onto the upper hemisphere, for the
/// two-sided reflection BSDFs: returns `(wo, wi)` with `wo.z ≥ 0`, or `None` when `wo` and `wi`
/// lie on different sides (no reflection there) or one is tangent.
#[inline]
fn reflection_configuration(wo: Vec3, wi: Vec3) -> Option<(Vec3, Vec3)> {
    let same_side = wo.z * wi.z;
    if same_side.is_nan() || same_side <= 0.0 {
        return None;
    }
    let flip = Vec3::new(1.0, 1.0, wo.z.signum());
    Some((wo * flip, wi * flip))
}

/// Mirror direction of `wo` about the local normal: `(−x, −y, z)`.
#[inline]
fn reflect_local(wo: Vec3) -> Vec3 {
    Vec3::new(-wo.x, -wo.y, wo.z)
}

/// Rec. 709 luminance weights: Y = 0.2126 r + 0.7152 g + 0.0722 b.
pub(crate) const LUMINANCE_WEIGHTS: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

/// Rec. 709 luminance, (w_r r + w_g g) + w_b b in that order (the gather's AVX2 row,
/// `integrator::gather::avx2`, sums in the same order); used to split sampling effort between
/// lobes, and by culling and the firefly statistics.
#[inline]
pub(crate) fn luminance(c: Vec3) -> f32 {
    c.dot(LUMINANCE_WEIGHTS)
}
