//! A soft shadow: a square area light over a floor, an occluding square between them, path
//! traced at equal sample counts with each sampler.
//!
//! The scene is built in code ([`soft_shadow_scene`]): a 4 × 4 floor at y = 0, a 0.6 × 0.6
//! light at y = 1.2 facing down (radiance 6), an occluding 0.5 × 0.5 square at y = 0.5 turned
//! 30° about y (so the penumbra's edges cross the light's strata obliquely), the camera low
//! enough that the light is just outside the frame. Rendered by the path tracer with
//! `max_depth = 2`: the first vertex gets its full direct light (NEE and the BSDF-sampled ray
//! that hits the light, MIS-weighted), the second vertex only adds the little light the
//! occluder's top reflects. So the error is essentially the error of integrating the light's
//! visible part, the talk's soft-shadow demonstration, through the renderer's real dimensions
//! (light choice, 2-D light point, 2-D BSDF direction).
//!
//! Reference: the same scene at [`SoftShadowOptions::reference_spp`] with `random` (independent
//! samples, so its own error is known from the per-pixel variance; a different seed from the
//! renders compared).

use super::{equal_spp_table, render_path_traced, EqualSppTable};
use crate::camera::CameraDesc;
use crate::error::Result;
use crate::film::Image;
use crate::material::MaterialParams;
use crate::sampling::SamplerKind;
use crate::scene::{LoadStats, RenderDefaults, Scene, SceneDescription, TriangleMesh};
use glam::Vec3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Path vertices: direct light at the first vertex, complete with its MIS partner.
pub const MAX_DEPTH: u32 = 2;

/// The soft-shadow scene at `resolution`.
pub fn soft_shadow_scene_description(resolution: (u32, u32)) -> SceneDescription {
    let mut mesh = TriangleMesh::default();
    // A quad a-b-c-d as triangles (a, b, c), (a, c, d): normal (b − a) × (c − a).
    let mut quad = |corners: [Vec3; 4], material: u32| {
        let base = mesh.positions.len() as u32;
        mesh.positions.extend_from_slice(&corners);
        mesh.triangles
            .extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
        mesh.material.extend([material, material]);
    };
    let floor = 2.0;
    quad(
        [
            Vec3::new(-floor, 0.0, -floor),
            Vec3::new(-floor, 0.0, floor),
            Vec3::new(floor, 0.0, floor),
            Vec3::new(floor, 0.0, -floor),
        ],
        0,
    );
    let (a, h) = (0.3, 1.2);
    quad(
        [
            Vec3::new(-a, h, -a),
            Vec3::new(a, h, -a),
            Vec3::new(a, h, a),
            Vec3::new(-a, h, a),
        ],
        1,
    );
    let (half, angle) = (0.25f32, 30f32.to_radians());
    let centre = Vec3::new(0.1, 0.5, 0.05);
    let turn = |x: f32, z: f32| {
        centre
            + Vec3::new(
                x * angle.cos() - z * angle.sin(),
                0.0,
                x * angle.sin() + z * angle.cos(),
            )
    };
    quad(
        [
            turn(-half, -half),
            turn(-half, half),
            turn(half, half),
            turn(half, -half),
        ],
        2,
    );
    let diffuse = |name: &str, kd: f32| MaterialParams {
        name: name.into(),
        kd: Vec3::splat(kd),
        ..MaterialParams::default()
    };
    let light = MaterialParams {
        name: "light".into(),
        kd: Vec3::ZERO,
        ke: Vec3::splat(6.0),
        ..MaterialParams::default()
    };
    SceneDescription {
        name: "soft-shadow".into(),
        source: PathBuf::from("<figures>/soft-shadow"),
        camera: CameraDesc {
            eye: Vec3::new(0.0, 0.9, -3.0),
            target: Vec3::new(0.0, 0.0, 0.3),
            up: Vec3::Y,
            fov_y_degrees: 40.0,
        },
        resolution,
        render: RenderDefaults::default(),
        textures: Vec::new(),
        stats: LoadStats {
            triangles: mesh.triangles.len(),
            vertices: mesh.positions.len(),
            distinct_positions: mesh.positions.len(),
            ..LoadStats::default()
        },
        mesh,
        materials: vec![diffuse("floor", 0.8), light, diffuse("occluder", 0.3)],
        point_lights: Vec::new(),
        spot_lights: Vec::new(),
    }
}

/// The soft-shadow scene, committed to Embree.
///
/// # Errors
/// An Embree failure.
pub fn soft_shadow_scene(resolution: (u32, u32)) -> Result<Scene> {
    Scene::new(soft_shadow_scene_description(resolution))
}

/// Parameters of the study.
#[derive(Clone, Debug, PartialEq)]
pub struct SoftShadowOptions {
    /// Film size.
    pub resolution: (u32, u32),
    /// Sample counts compared.
    pub spps: Vec<u32>,
    /// Samples per pixel of the reference.
    pub reference_spp: u32,
}

impl Default for SoftShadowOptions {
    /// 64 × 64, 4 and 16 spp, reference 2048 spp.
    fn default() -> Self {
        SoftShadowOptions {
            resolution: (64, 64),
            spps: vec![4, 16],
            reference_spp: 2048,
        }
    }
}

/// The measured soft shadow.
#[derive(Clone, Debug)]
pub struct SoftShadowStudy {
    /// The options used.
    pub options: SoftShadowOptions,
    /// The reference image.
    pub reference: Image,
    /// RMSE per sampler and spp (no mask: no pixel sees the light).
    pub table: EqualSppTable,
}

/// Seed of the reference, distinct from the compared renders' seed 0.
const REFERENCE_SEED: u64 = 0x5eed;

/// Renders the reference and every sampler at every spp, and measures RMSE.
///
/// # Errors
/// A failed render.
pub fn soft_shadow_study(options: &SoftShadowOptions) -> Result<SoftShadowStudy> {
    let scene = soft_shadow_scene(options.resolution)?;
    let (reference, variance) = render_path_traced(
        &scene,
        SamplerKind::Random,
        REFERENCE_SEED,
        options.reference_spp,
        options.resolution,
        Some(MAX_DEPTH),
    )?;
    let mask = vec![true; reference.pixels().len()];
    let table = equal_spp_table(
        &scene,
        &reference,
        &variance,
        &options.spps,
        Some(MAX_DEPTH),
        &mask,
    )?;
    Ok(SoftShadowStudy {
        options: options.clone(),
        reference,
        table,
    })
}

impl SoftShadowStudy {
    /// `soft-shadow-reference.png` and `soft-shadow-<sampler>-<spp>spp.png` (sRGB previews).
    ///
    /// # Errors
    /// A file cannot be written.
    pub fn write_pictures(&self, out: &Path) -> Result<()> {
        self.table
            .write_pictures(out, "soft-shadow", &self.reference)
    }

    /// The table as markdown.
    pub fn markdown(&self) -> String {
        let (w, h) = self.options.resolution;
        let mut s = String::from("## Soft shadow: sampling an area light\n\n");
        let _ = writeln!(
            s,
            "A square light over a floor with an occluding square (`src/figures/soft_shadow.rs`), \
             {w} × {h}, path tracer with max_depth {MAX_DEPTH} (direct light, NEE + MIS). RMSE \
             against a {}-spp `random` render (another seed). Pictures: \
             `soft-shadow-reference.png`, `soft-shadow-<sampler>-<spp>spp.png`.\n",
            self.options.reference_spp
        );
        s.push_str(&self.table.markdown(None));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quasi_random_soft_shadows_beat_random_at_equal_sample_count() {
        // 32 × 32 at 16 spp against a 512-spp reference. Random's RMSE at 16 spp is about
        // 5.7× the reference's own error (sqrt(512/16)), so the reference inflates it by ~1.5%;
        // 1024 pixel errors measure each RMSE to ~2% (1/sqrt(2·1024)). Measured: random
        // 1.15e-2, jittered 7.9e-3, halton 7.4e-3, sobol 5.8e-3, lattice 5.1e-3, asserted with margin: every stratified kind
        // below 0.9 × random.
        let study = soft_shadow_study(&SoftShadowOptions {
            resolution: (32, 32),
            spps: vec![16],
            reference_spp: 512,
        })
        .unwrap();
        let random = study.table.rmse(SamplerKind::Random, 16).unwrap().0;
        for &kind in &SamplerKind::ALL[1..] {
            let e = study.table.rmse(kind, 16).unwrap().0;
            eprintln!("{}: {e:.4e} (random {random:.4e})", kind.name());
            assert!(e < 0.9 * random, "{}: {e} vs random {random}", kind.name());
        }
        assert_eq!(study.reference.invalid_values(), 0);
    }
}
