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
//! (M p_L)²), w_light = 1 − w_cam, with the densities of the vertices the two strategies make
//! differently, as in a bidirectional path tracer (Veach's thesis §10.2; pbrt-v3's BDPT weights),
//! chain vertices counting 1 on both sides as pbrt counts delta vertices:
//!
//!   p_C = p_cam(y) · p_c(y: c → s₁) |cos θ_{s₁}| / d²(y, s₁)
//!   p_L = p(z) · (|cos θ_{z→s_k}| / π) · |cos θ_{s_k}| / d²(z, s_k)
//!
//! with p_cam(y) = W(y) |cos θ_y| (the pixel's area density at y) and p_c the density of a
//! connectable-lobe sample at y. Decisions, and why: p(z) is the emitter's exact density
//! (light choice × 1/area) when z is the emitter, and the uniform 1/(scene area) when z is a
//! surface vertex; z's outgoing density is the cosine density whatever z's lobes. Both are
//! functions of the path only (any such function gives an unbiased combination, since the two
//! weights sum to one for every path), and they keep the weight independent of how z itself was
//! lit, which the camera side cannot know for a residual hit. Paths from point and spot lights
//! through a chain to y are light tracing's alone (w_light = 1): no camera path can hit a point.
//!
//! Memory: the splats of a pass are a sorted list of (pixel, value), not a film, so a batch of
//! passes costs what the passes splat.

use super::walk::{walk_light_path, ChainOrigin, LightVertex};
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
    /// 1 / (total surface area of the scene): p(z) of a surface vertex z.
    pub inverse_scene_area: f32,
}

impl CausticMis {
    /// S p_C for y seen by the camera with area density `p_cam`, a connectable-lobe density
    /// `pdf_y` toward s₁, which lies at squared distance `d2` with `cos_s1` to its normal.
    pub fn camera_density(&self, p_cam: f32, pdf_y: f32, cos_s1: f32, d2: f32) -> f64 {
        self.camera_samples as f64 * p_cam as f64 * pdf_y as f64 * (cos_s1 as f64).abs()
            / d2 as f64
    }

    /// M p_L for the chain origin z (area density `z_density`; `None` for a point light) whose
    /// chain starts at s_k.
    pub fn light_density(&self, z: Vec3, z_ng: Vec3, z_density: Option<f32>, sk: Vec3, sk_ng: Vec3) -> f64 {
        let Some(pz) = z_density else {
            return f64::INFINITY;
        };
        let d = (sk - z).as_dvec3();
        let d2 = d.length_squared();
        if !(d2 > 0.0) {
            return f64::INFINITY;
        }
        let w = d / d2.sqrt();
        let cos_z = w.dot(z_ng.as_dvec3()).abs();
        let cos_sk = w.dot(sk_ng.as_dvec3()).abs();
        self.light_paths as f64 * pz as f64 * cos_z * FRAC_1_PI * cos_sk / d2
    }

    /// M p_L of a chain origin recorded by a light path.
    pub fn light_density_of(&self, o: &ChainOrigin) -> f64 {
        self.light_density(o.z, o.z_ng, o.z_density, o.sk, o.sk_ng)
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
                    if let Some(splat) = splat_to_camera(scene, split, camera, mis, v, &mut shadow) {
                        entries.push(splat);
                    }
                };
                walk_light_path(
                    scene,
                    split,
                    &mut stream,
                    mis.inverse_scene_area,
                    &mut rays,
                    &mut |_| {},
                    &mut vertex,
                );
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
    let bsdf = &scene.material(hit.material).bsdf;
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
        let (s1, s1_ng) = v.previous;
        let d2 = (s1 - hit.p).length_squared();
        let p_cam = importance * to_eye.dot(hit.ng).abs();
        let camera_density = mis.camera_density(
            p_cam,
            split.pdf_connectable(bsdf, wo, wi),
            v.toward_light.dot(s1_ng),
            d2,
        );
        value *= 1.0 - mis.camera_weight(camera_density, mis.light_density_of(origin));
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
