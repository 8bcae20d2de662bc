//! Caustic light tracing: light paths of their own budget, splatted onto the film where they
//! reach a connectable vertex through chain lobes (L … S⁺ D E), combined with the camera-side
//! estimate of the same light by multiple importance sampling.
//!
//! Two strategies make a path x₀ … z s_k … s₁ y c (y seen directly by the camera c, s_i chain
//! vertices, z the last vertex the light left through a connectable lobe or the emitter):
//!
//! - **light tracing**: M light paths per pass; the vertex y is connected to the camera,
//!   `α f_c(y) |cos θ_y| W(y) / M` (pinhole importance W per pixel, [`Camera::project`]);
//! - **camera gathering**: S camera samples per pixel and pass; at y a connectable-lobe
//!   direction hits s₁, the chain is followed to z, and z's light (emission, VPL sum and residual
//!   of the same estimator) is taken.
//!
//! Each is weighted by the power heuristic with sample counts, w_cam = (S p_C)² / ((S p_C)² +
//! (M p_L)²), w_light = 1 − w_cam (Veach's thesis §9.2), with the densities of the ray at the two
//! ends of the chain in ray space (area × projected solid angle), which mirrors and glass carry
//! through unchanged (étendue; the η² of refraction is left out):
//!
//!   p_C = p_cam(y) · p_c(y: c → ω) / |cos θ_y(ω)|,      p_L = p(z) · p_ω(z → ω_z) / |cos θ_z(ω_z)|
//!
//! with p_cam(y) = W(y) |cos θ_y(c)| the pixel's area density at y and p_c the density of a
//! connectable-lobe sample at y. For one plane mirror this is the exact ratio of the two
//! strategies' densities of the path (both convert to the same unfolded distance, which cancels);
//! for curved chains it leaves out the chain's focusing, as a bidirectional path tracer's weights
//! leave out delta vertices. z's outgoing density is the cosine density p_ω/|cos| = 1/π (exact for
//! an area emitter), and p(z) = light choice × 1/area.
//!
//! Decision: chains whose origin z is a **surface vertex** (L … D S⁺ D E: light that reached z
//! indirectly) are light tracing's alone (w_light = 1), and so are chains from point and spot
//! lights (no camera path can hit a point). Camera gathering would take them through the VPL sum
//! at z, whose light comes from the pass's N shared light paths (32 by default), where light
//! tracing has M independent ones per pass (one per pixel); a path-density weight counts neither
//! the sharing nor the VPL estimate's own variance. Measured (`caustic_strategies_agree_…`, 32²,
//! 64 passes, total per-pixel variance): with those chains weighted by a path-density proxy as
//! well, MIS was worse than light tracing alone on both the mirror and the glass scene (1.296 vs
//! 1.268, 1.959 vs 1.300); with them given to light tracing, below it on both (1.2673 vs 1.2675,
//! 1.2995 vs 1.2997) and far below gathering alone (1.673, 2.322). Any such split is unbiased: the
//! two weights sum to one for every path.
//!
//! Memory: the splats of a pass are a sorted list of (pixel, value), not a film, so a batch of
//! passes costs what the passes splat.

use super::walk::{walk_light_path, LightVertex};
use crate::camera::Camera;
use crate::geometry::Ray;
use crate::integrator::{contributes, RayCounts};
use crate::material::LobeSplit;
use crate::sampling::Sampler;
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;

/// How the light that reaches a camera-seen vertex through chain lobes is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CausticStrategy {
    /// Both strategies, weighted by the power heuristic (the default).
    Mis,
    /// Light tracing alone.
    LightTracing,
    /// Camera-side gathering alone (no caustic light paths are traced).
    Gathering,
}

impl CausticStrategy {
    /// CLI name.
    pub fn name(self) -> &'static str {
        match self {
            CausticStrategy::Mis => "mis",
            CausticStrategy::LightTracing => "light",
            CausticStrategy::Gathering => "gather",
        }
    }

    /// From a CLI name.
    pub fn from_name(name: &str) -> Option<Self> {
        [
            CausticStrategy::Mis,
            CausticStrategy::LightTracing,
            CausticStrategy::Gathering,
        ]
        .into_iter()
        .find(|s| s.name() == name)
    }
}

/// The two strategies' sample counts and the MIS weight between them (module documentation).
#[derive(Clone, Copy, Debug)]
pub struct CausticMis {
    /// Which strategies run.
    pub strategy: CausticStrategy,
    /// S: camera samples per pixel and pass.
    pub camera_samples: u32,
    /// M: caustic light paths per pass.
    pub light_paths: u32,
}

impl CausticMis {
    /// S p_C for y seen by the camera with area density `p_cam`, whose chain direction has the
    /// connectable-lobe density `pdf_y` and the cosine `cos_y` at y.
    pub fn camera_density(&self, p_cam: f32, pdf_y: f32, cos_y: f32) -> f64 {
        self.camera_samples as f64 * p_cam as f64 * pdf_y as f64 / (cos_y as f64).abs()
    }

    /// M p_L for a chain origin z of area density `z_density` (`None`: a point or spot light, or
    /// a surface vertex, which only light tracing takes).
    pub fn light_density(&self, z_density: Option<f32>) -> f64 {
        match z_density {
            Some(pz) => self.light_paths as f64 * pz as f64 * FRAC_1_PI,
            None => f64::INFINITY,
        }
    }

    /// The camera strategy's weight w_cam from S p_C and M p_L (power heuristic); the light
    /// strategy's is 1 − w_cam. With one strategy alone it is 1 or 0.
    pub fn camera_weight(&self, camera: f64, light: f64) -> f32 {
        match self.strategy {
            CausticStrategy::Gathering => 1.0,
            CausticStrategy::LightTracing => 0.0,
            CausticStrategy::Mis => {
                if !(camera > 0.0) || light == f64::INFINITY {
                    0.0
                } else if !(light > 0.0) || camera == f64::INFINITY {
                    1.0
                } else {
                    let r = light / camera;
                    (1.0 / (1.0 + r * r)) as f32
                }
            }
        }
    }
}

/// The caustic splats of one pass, sorted by pixel (row-major index), with the start of each row.
#[derive(Debug, Default)]
pub struct CausticSplats {
    entries: Vec<(u32, Vec3)>,
    row_start: Vec<u32>,
}

impl CausticSplats {
    /// The splats of row `y`, in pixel order (several per pixel in path order).
    pub fn row(&self, y: u32) -> &[(u32, Vec3)] {
        match (
            self.row_start.get(y as usize),
            self.row_start.get(y as usize + 1),
        ) {
            (Some(&a), Some(&b)) => &self.entries[a as usize..b as usize],
            _ => &[],
        }
    }

    /// Number of splats.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when nothing was splatted.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.entries.len() * std::mem::size_of::<(u32, Vec3)>() + self.row_start.len() * 4
    }
}

/// Caustic paths per task of the parallel loop (the concatenation is in path order).
const PATHS_PER_TASK: u32 = 1024;

/// The caustic splats of pass `pass`: light paths `[pass·M, (pass+1)·M)` of the caustic sequence.
pub fn trace_caustics(
    scene: &Scene,
    split: &LobeSplit,
    sampler: &Sampler,
    camera: &Camera,
    mis: &CausticMis,
    pass: u64,
) -> (CausticSplats, RayCounts) {
    let m = mis.light_paths;
    let tasks = m.div_ceil(PATHS_PER_TASK);
    let parts: Vec<(Vec<(u32, Vec3)>, RayCounts)> = (0..tasks)
        .into_par_iter()
        .map(|t| {
            let mut rays = RayCounts::default();
            let mut entries = Vec::new();
            let end = ((t + 1) * PATHS_PER_TASK).min(m);
            for j in t * PATHS_PER_TASK..end {
                let mut stream = sampler.caustic_path(pass * m as u64 + j as u64);
                let mut shadow = 0u64;
                let mut vertex = |v: &LightVertex| {
                    if let Some(splat) = splat_to_camera(scene, split, camera, mis, v, &mut shadow)
                    {
                        entries.push(splat);
                    }
                };
                walk_light_path(scene, split, &mut stream, &mut rays, &mut vertex);
                rays.shadow += shadow;
            }
            (entries, rays)
        })
        .collect();
    let mut rays = RayCounts::default();
    let mut entries = Vec::with_capacity(parts.iter().map(|p| p.0.len()).sum());
    for (e, r) in parts {
        entries.extend(e);
        rays.add(&r);
    }
    // Stable: several splats of one pixel keep path order, so every sum is deterministic.
    entries.sort_by_key(|e| e.0);
    let (width, height) = camera.resolution();
    let row_start = (0..=height)
        .map(|y| entries.partition_point(|e| e.0 < y * width) as u32)
        .collect();
    (CausticSplats { entries, row_start }, rays)
}

/// Light tracing: `w_light α f_c(y) |cos θ_y| W(y) / M` for light-path vertex y reached through
/// chain lobes, if the eye sees y; `(pixel, value)`.
fn splat_to_camera(
    scene: &Scene,
    split: &LobeSplit,
    camera: &Camera,
    mis: &CausticMis,
    v: &LightVertex,
    shadow: &mut u64,
) -> Option<(u32, Vec3)> {
    let origin = v.chain.as_ref()?;
    let hit = v.hit;
    let bsdf = v.bsdf;
    if !split.has_connectable(bsdf) {
        return None;
    }
    let (film, importance) = camera.project(hit.p)?;
    let to_eye = (camera.eye() - hit.p).normalize();
    if to_eye.dot(hit.ng) * v.toward_light.dot(hit.ng) <= 0.0 {
        return None;
    }
    let wo = v.frame.to_local(to_eye);
    let wi = v.frame.to_local(v.toward_light);
    let f = split.eval_connectable(bsdf, wo, wi);
    let n = mis.light_paths as f32;
    let mut value = v.beta / n * f * to_eye.dot(hit.ns).abs() * importance;
    if !contributes(value) {
        return None;
    }
    if mis.strategy == CausticStrategy::Mis {
        let p_cam = importance * to_eye.dot(hit.ng).abs();
        let camera_density = mis.camera_density(p_cam, split.pdf_connectable(bsdf, wo, wi), wi.z);
        value *= 1.0 - mis.camera_weight(camera_density, mis.light_density(origin.z_density));
        if !contributes(value) {
            return None;
        }
    }
    *shadow += 1;
    if scene.occluded(&Ray::shadow(hit.p, hit.ng, camera.eye(), None)) {
        return None;
    }
    let (width, _) = camera.resolution();
    Some((film.y as u32 * width + film.x as u32, value))
}
