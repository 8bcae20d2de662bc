//! Instant radiosity, ray traced, with the weak singularity bounded and compensated.
//!
//! At the first non-specular camera vertex y, seen from z (camera paths first follow mirror and
//! glass chains, adding L_e wherever they meet an emitter):
//!
//!   L(y→z) = L_e(y→z) + Σ_j L_j(x_j→y) f_r(x_j, y, z) V(x_j, y) min{G(x_j, y), b}      (VPL sum)
//!          + ∫ L(h(y,ω)→y) f_r(ω, y, z) · max{G(h, y) − b, 0} / G(h, y) · |cos θ_y| dω   (residual)
//!
//! with G(x, y) = |cos θ_x| |cos θ_y| / ‖x − y‖² (shading normals, the same `geometric_term` for
//! the bound and the residual weight, so min{G,b} + max{G−b,0} = G exactly). The residual
//! integral (Kollig & Keller, "Illumination in the Presence of Weak Singularities") is estimated by
//! `residual_rays`: one direction ω ~ f_r |cos| / p from y, and L at the hit h by the *same*
//! estimator recursively (L_e(h→y) + VPL sum at h + its own residual), ended by Russian roulette,
//! never by a depth cap. Since G ≤ |cos θ_y| / d², only hits closer than √(|cos θ_y| / b) can have
//! G > b, so the residual ray is traced only that far; a miss or a hit with G ≤ b adds exactly 0.
//! The total is unbiased for the unbounded solution; only bounding (`ir-clamped`) is the talk's
//! "biased result of only bounding", darker in corners; `ir-unbounded` is the raw VPL estimator.
//!
//! Decisions:
//! - **Direct light is in the VPL sum**: the emitter vertices of the light paths are VPLs (the
//!   point lights approximating the area light, as in the accumulation buffer), so the clamp
//!   bounds them too, and the residual recursion adds L_e(h→y) at emitter hits: emission is counted
//!   exactly once either way (no separate next-event estimation).
//! - **What is bounded: G alone**, not the whole kernel f_r·f_vpl·G. Glossy VPLs stay spiky (that
//!   is variance, not bias), but the residual is then exactly the integral above, with no BSDF at
//!   the far end to bound. Point and spot lights are never bounded: no residual ray can hit a
//!   point, so their clamped-away energy could not be added back.
//! - **Interleaving**: each pass takes S camera samples per pixel; sample i connects to VPL subset
//!   i (light paths j ≡ i mod S), weighted by S. The total shadow rays per pixel and pass stay the
//!   number of VPLs, while anti-aliasing gets S samples (Keller & Heidrich, "Interleaved Sampling").
//! - **The automatic bound** b = (5 / D)², D the scene's bounding-box diagonal: residual rays are
//!   at most D/5 long. G scales as 1/length², so b scales with the scene, and a scaled scene
//!   renders the same image (tested). The factor was chosen by equal-time error on the Cornell
//!   box at 256², 8 s (RMSE against a 6210-spp path-traced reference): (10/D)² 3.9e-3,
//!   (5/D)² 3.4e-3, (3.3/D)² 3.6e-3, (2.5/D)² 6.4e-3, (20/D)² 5.1e-3 — smaller b moves more of
//!   the estimate from VPL splotches to path-traced residual rays, until those dominate.
//! - **Left out where the scene does not need it**: no residual rays when b = ∞, no caustic
//!   splatting without specular materials, no shadow ray for a VPL whose contribution is exactly
//!   zero (back-facing, behind the light, outside a spot cone).
//!
//! # Parameters
//! | name        | meaning                                              | default          |
//! |-------------|------------------------------------------------------|------------------|
//! | `bound`     | b, in 1/length² of the scene's units                 | (5/D)²           |
//! | `vpl_paths` | light paths per pass (N)                             | 32               |
//! | `subsets`   | camera samples per pixel per pass = VPL subsets (S)  | 8                |

use super::RayCounts;
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::geometry::{offset_ray_origin, Frame, Ray};
use crate::material::TransportMode;
use crate::sampling::{dimensions as dim, SampleStream, Sampler};
use crate::scene::{Scene, SurfaceHit};
use crate::vpl::{generate_pass, Vpl, VplKind, VplPass};
use glam::Vec3;

/// Vertices after which a camera path is cut even if roulette has not ended it (counted).
pub const SAFETY_DEPTH: u32 = 1024;
/// Default light paths per pass.
pub const DEFAULT_VPL_PATHS: u32 = 32;
/// Default camera samples per pixel per pass (= VPL subsets).
pub const DEFAULT_SUBSETS: u32 = 8;
/// Shadow rays handed to Embree at once (two packets of 8): a subset holds about N·v/S VPLs
/// (≈ 13 at the defaults), and the stack buffers are re-initialised per gather, so small is fast.
const SHADOW_BATCH: usize = 16;

/// How the weak singularity is treated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bounding {
    /// min{G, b} plus the residual: unbiased.
    Compensated,
    /// min{G, b} only: biased (dark corners).
    Clamped,
    /// Raw G: unbiased, with the weak singularity's splotches.
    Unbounded,
}

/// Geometric term G(x, y) = |cos θ_x| |cos θ_y| / ‖x − y‖² from the two cosines and the squared
/// distance.
#[inline]
pub fn geometric_term(cos_x: f32, cos_y: f32, distance_squared: f32) -> f32 {
    cos_x.abs() * cos_y.abs() / distance_squared
}

/// The bounded geometric term min{G, b}.
#[inline]
pub fn clamp_bound(g: f32, b: f32) -> f32 {
    g.min(b)
}

/// The fraction of G that bounding removed, max{G − b, 0} / G: the residual's weight.
#[inline]
pub fn residual_weight(g: f32, b: f32) -> f32 {
    if g > b {
        (g - b) / g
    } else {
        0.0
    }
}

/// How far a residual ray can find G > b: G ≤ |cos θ_y| / d², so d < √(|cos θ_y| / b).
#[inline]
pub fn residual_range(cos_y: f32, b: f32) -> f32 {
    (cos_y.abs() / b).sqrt()
}

/// The automatic bound for a scene of bounding-box diagonal `diagonal`: b = (5 / D)².
pub fn automatic_bound(diagonal: f32) -> f32 {
    let d = diagonal.max(f32::MIN_POSITIVE);
    (5.0 / d) * (5.0 / d)
}

/// Instant radiosity (see the module documentation).
#[derive(Clone, Debug)]
pub struct InstantRadiosity {
    bounding: Bounding,
    bound: f32,
    automatic: bool,
    paths: u32,
    subsets: u32,
    splat: bool,
}

impl InstantRadiosity {
    /// The estimator for `scene`; `bound` None = automatic, ignored for [`Bounding::Unbounded`].
    ///
    /// # Errors
    /// A bound that is not positive, zero light paths or subsets, more subsets than paths.
    pub fn new(
        bounding: Bounding,
        bound: Option<f32>,
        paths: Option<u32>,
        subsets: Option<u32>,
        scene: &Scene,
    ) -> Result<Self> {
        let paths = paths.unwrap_or(DEFAULT_VPL_PATHS);
        let subsets = subsets.unwrap_or(DEFAULT_SUBSETS.min(paths.max(1)));
        if paths == 0 {
            return Err(Error::Settings("--vpl-paths must be at least 1".into()));
        }
        if subsets == 0 || subsets > paths {
            return Err(Error::Settings(format!(
                "--samples-per-pass {subsets}: expected 1 to --vpl-paths ({paths}), one VPL subset per camera sample"
            )));
        }
        if let Some(b) = bound {
            if !(b > 0.0) || b.is_nan() {
                return Err(Error::Settings(format!(
                    "--bound {b}: expected a positive number (or inf)"
                )));
            }
        }
        let (bound, automatic) = match (bounding, bound) {
            (Bounding::Unbounded, _) => (f32::INFINITY, false),
            (_, Some(b)) => (b, false),
            (_, None) => (automatic_bound(scene.bounds_diagonal()), true),
        };
        Ok(InstantRadiosity {
            bounding,
            bound,
            automatic,
            paths,
            subsets,
            splat: scene.features().specular,
        })
    }

    /// Camera samples per pixel per pass.
    pub fn samples_per_pass(&self) -> u32 {
        self.subsets
    }

    /// The bound b in use (∞ when unbounded).
    pub fn bound(&self) -> f32 {
        self.bound
    }

    /// True when residual rays are traced.
    fn compensates(&self) -> bool {
        self.bounding == Bounding::Compensated && self.bound.is_finite()
    }

    /// What the integrator does on `scene`.
    pub fn plan(&self, scene: &Scene) -> String {
        let bound = if self.bound.is_finite() {
            format!(
                "b = {:.4e}{}",
                self.bound,
                if self.automatic {
                    " (auto: (5/diagonal)^2)"
                } else {
                    ""
                }
            )
        } else {
            "b = inf".to_string()
        };
        format!(
            "instant radiosity: {} light paths/pass from {} lights, {} samples/pixel/pass in interleaved VPL subsets, {}, {}, {}",
            self.paths,
            scene.lights().lights().len(),
            self.subsets,
            bound,
            match (self.bounding, self.compensates()) {
                (Bounding::Compensated, true) => "bounded + residual rays (unbiased)",
                (Bounding::Clamped, _) => "bounded only (biased)",
                _ => "unbounded",
            },
            if self.splat { "caustic splatting (specular materials)" } else { "no specular materials" }
        )
    }

    /// The VPLs (and caustic splats) of pass `pass`.
    pub fn prepare_pass(
        &self,
        scene: &Scene,
        sampler: &Sampler,
        camera: &Camera,
        pass: u64,
    ) -> VplPass {
        generate_pass(
            scene,
            sampler,
            camera,
            pass,
            self.paths,
            self.subsets,
            self.splat,
        )
    }

    /// Radiance along camera ray `ray` for camera sample `subset` of the pass.
    pub fn radiance(
        &self,
        scene: &Scene,
        pass: &VplPass,
        subset: usize,
        mut ray: Ray,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> Vec3 {
        let mut radiance = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        for depth in 0..SAFETY_DEPTH {
            // ---- trace; emitted radiance (one-sided) at every vertex of the specular chain --------
            counts.closest += 1;
            let Some(hit) = scene.intersect(&ray) else {
                return radiance;
            };
            let material = scene.material(hit.material);
            let wo = -ray.dir.normalize();
            if material.is_emissive() && wo.dot(hit.ng) > 0.0 {
                radiance += beta * material.emission;
            }
            // ---- first non-specular vertex: VPL sum + residual, and done -----------------------
            if material.bsdf.has_non_delta() {
                return radiance
                    + beta * self.reflected(scene, pass, subset, hit, wo, depth, stream, counts);
            }
            // ---- specular chain: mirrors and glass --------------------------------------------
            let (u_lobe, u_dir, u_roulette) = vertex_samples(stream, depth);
            let frame = Frame::from_normal(hit.ns);
            let Some(bs) =
                material
                    .bsdf
                    .sample(frame.to_local(wo), u_lobe, u_dir, TransportMode::Radiance)
            else {
                return radiance;
            };
            beta *= bs.weight;
            if depth >= 2 {
                let q = beta.max_element().min(1.0);
                if !(q > 0.0) || u_roulette >= q {
                    return radiance;
                }
                beta /= q;
            }
            ray = Ray::spawn(hit.p, hit.ng, frame.to_world(bs.wi));
        }
        counts.capped_paths += 1;
        radiance
    }

    /// Reflected radiance at non-specular `y` toward `wo`, by the same estimator at every level
    /// (iteratively):
    ///
    ///   L_r(y) ≈ VPL sum at y
    ///          + [residual]  f|cos|/p · max{G−b,0}/G · L(h→y)          if ω's first hit h is non-specular
    ///          + [specular]  f|cos|/p · Π(chain) · L(z→chain)           if ω's first hit is specular,
    ///
    /// with one BSDF-sampled direction ω serving both. The specular term is the light arriving at
    /// y *through* mirrors and glass, which no VPL sum contains; at a vertex the camera sees
    /// directly, the caustic splats of the light paths already carry it, so it is gathered only at
    /// vertices seen through a camera-side specular chain, at residual hits and at chain ends.
    /// L at h or z is L_e + the same estimate there. Russian roulette on each level's weight ends
    /// the recursion.
    #[allow(clippy::too_many_arguments)]
    fn reflected(
        &self,
        scene: &Scene,
        pass: &VplPass,
        subset: usize,
        mut y: SurfaceHit,
        mut wo: Vec3,
        mut depth: u32,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> Vec3 {
        let mut total = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        // The splats cover the specular-incident light at vertices the camera sees directly.
        let mut seen_by_camera = depth == 0;
        while depth < SAFETY_DEPTH {
            total += beta * self.vpl_sum(scene, pass, subset, &y, wo, counts);
            let gather = self.splat && !seen_by_camera;
            if !self.compensates() && !gather {
                return total;
            }
            // ---- one direction ω ~ f_r|cos|/p for the residual and the specular gather ---------
            let (u_lobe, u_dir, u_roulette) = vertex_samples(stream, depth);
            depth += 1;
            let bsdf = &scene.bsdf_at(&y);
            let frame = Frame::from_normal(y.ns);
            let Some(bs) = bsdf.sample(frame.to_local(wo), u_lobe, u_dir, TransportMode::Radiance)
            else {
                return total;
            };
            let dir = frame.to_world(bs.wi);
            if bs.delta || dir.dot(y.ng) * wo.dot(y.ng) <= 0.0 {
                return total;
            }
            let cos_y = bs.wi.z.abs();
            let range = if self.compensates() {
                residual_range(cos_y, self.bound)
            } else {
                0.0
            };
            // Without the gather, only the residual's short range matters.
            let t_max = if gather { f32::INFINITY } else { range };
            counts.closest += 1;
            counts.residual += 1;
            let Some(h) = scene.intersect(&Ray::spawn_bounded(y.p, y.ng, dir, t_max)) else {
                return total;
            };
            let h_material = scene.material(h.material);

            let (weight, next, next_wo) = if h_material.bsdf.has_non_delta() {
                // ---- residual: what bounding removed, max{G−b,0}/G ------------------------------
                let wo_h = -dir;
                let d2 = (h.p - y.p).length_squared();
                if !self.compensates() || d2 >= range * range {
                    return total;
                }
                let g = geometric_term(cos_y, wo_h.dot(h.ns), d2);
                (bs.weight * residual_weight(g, self.bound), h, wo_h)
            } else {
                // ---- specular gather: follow the chain to its first non-specular vertex ---------
                // Where the splats carry the specular-incident light (y seen by the camera), a
                // residual ray that meets a mirror or glass adds nothing: that light is no part of
                // what bounding removed, and following it would count it twice.
                if !gather {
                    return total;
                }
                match self.specular_chain(scene, h, dir, &mut depth, stream, counts) {
                    Some((chain, emitted, z, wo_z)) => {
                        total += beta * bs.weight * emitted;
                        match z {
                            Some(z) => (bs.weight * chain, z, wo_z),
                            None => return total,
                        }
                    }
                    None => return total,
                }
            };
            let q = weight.max_element().min(1.0);
            if !(q > 0.0) || u_roulette >= q {
                return total;
            }
            beta *= weight / q;
            // ---- L(next → ·) = L_e + the same estimate at the next vertex ------------------------
            let next_material = scene.material(next.material);
            if next_material.is_emissive() && next_wo.dot(next.ng) > 0.0 {
                total += beta * next_material.emission;
            }
            y = next;
            wo = next_wo;
            seen_by_camera = false;
        }
        counts.capped_paths += 1;
        total
    }

    /// Follows a specular chain that starts at `h` (reached along `dir`): returns the chain's
    /// throughput to its first non-specular vertex z, the emission collected on the way
    /// (weighted by the throughput up to each emitter), and z with its outgoing direction (None
    /// when the chain escapes or is absorbed). `None` when the chain is ended by roulette.
    #[allow(clippy::type_complexity)]
    fn specular_chain(
        &self,
        scene: &Scene,
        mut h: SurfaceHit,
        mut dir: Vec3,
        depth: &mut u32,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> Option<(Vec3, Vec3, Option<SurfaceHit>, Vec3)> {
        let mut chain = Vec3::ONE;
        let mut emitted = Vec3::ZERO;
        while *depth < SAFETY_DEPTH {
            let material = scene.material(h.material);
            let wo = -dir;
            if material.bsdf.has_non_delta() {
                return Some((chain, emitted, Some(h), wo));
            }
            if material.is_emissive() && wo.dot(h.ng) > 0.0 {
                emitted += chain * material.emission;
            }
            let (u_lobe, u_dir, u_roulette) = vertex_samples(stream, *depth);
            *depth += 1;
            let frame = Frame::from_normal(h.ns);
            let bs = scene.bsdf_at(&h).sample(
                frame.to_local(wo),
                u_lobe,
                u_dir,
                TransportMode::Radiance,
            )?;
            let q = (chain * bs.weight).max_element().min(1.0);
            if !(q > 0.0) || u_roulette >= q {
                return Some((chain, emitted, None, wo));
            }
            chain *= bs.weight / q;
            dir = frame.to_world(bs.wi);
            counts.closest += 1;
            match scene.intersect(&Ray::spawn(h.p, h.ng, dir)) {
                Some(next) => h = next,
                None => return Some((chain, emitted, None, wo)),
            }
        }
        counts.capped_paths += 1;
        None
    }

    /// Σ_j L_j f_r V min{G, b} over VPL subset `subset`, at `y` toward `wo`.
    fn vpl_sum(
        &self,
        scene: &Scene,
        pass: &VplPass,
        subset: usize,
        y: &SurfaceHit,
        wo: Vec3,
        counts: &mut RayCounts,
    ) -> Vec3 {
        let scale = pass.subsets() as f32;
        let bsdf = &scene.bsdf_at(y);
        let frame = Frame::from_normal(y.ns);
        let wo_local = frame.to_local(wo);
        let side = wo.dot(y.ng);
        let receiver_diffuse = match bsdf {
            crate::material::Bsdf::Diffuse(d) => Some(d.albedo * std::f32::consts::FRAC_1_PI),
            _ => None,
        };
        // Every VPL that passes the side test lies on wo's side of y: one origin serves them all.
        let origin = offset_ray_origin(y.p, y.ng, wo);
        let mut rays = [Ray::new(Vec3::ZERO, Vec3::Z); SHADOW_BATCH];
        let mut values = [Vec3::ZERO; SHADOW_BATCH];
        let mut occluded = [false; SHADOW_BATCH];
        let mut queued = 0;
        let mut total = Vec3::ZERO;
        let mut flush = |queued: &mut usize, total: &mut Vec3, rays: &[Ray], values: &[Vec3]| {
            counts.shadow += *queued as u64;
            scene.occluded_batch(&rays[..*queued], &mut occluded[..*queued]);
            for i in 0..*queued {
                if !occluded[i] {
                    *total += values[i];
                }
            }
            *queued = 0;
        };
        for vpl in pass.subset(subset) {
            let Some(value) = self.unoccluded_contribution(
                scene,
                vpl,
                y,
                bsdf,
                &frame,
                wo_local,
                side,
                receiver_diffuse,
            ) else {
                continue;
            };
            rays[queued] = Ray::segment(origin, vpl.target);
            values[queued] = value;
            queued += 1;
            if queued == SHADOW_BATCH {
                flush(&mut queued, &mut total, &rays, &values);
            }
        }
        if queued > 0 {
            flush(&mut queued, &mut total, &rays, &values);
        }
        total * scale
    }

    /// min{G, b} for a bounded VPL contribution, with the bound asserted in debug builds. G is
    /// asserted not to be NaN first, because `f32::min(NaN, b)` is b: a NaN would pass as a
    /// perfectly bounded value and hide its cause.
    #[inline]
    fn bounded_geometric_term(&self, g: f32) -> f32 {
        debug_assert!(!g.is_nan(), "geometric term is NaN");
        let bounded = clamp_bound(g, self.bound);
        debug_assert!(
            bounded <= self.bound,
            "min{{G, b}} = {bounded} > b = {}",
            self.bound
        );
        bounded
    }

    /// L_j f_r min{G, b} of one VPL at y, before visibility; `None` when it is exactly zero (no
    /// shadow ray is spent on it).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn unoccluded_contribution(
        &self,
        scene: &Scene,
        vpl: &Vpl,
        y: &SurfaceHit,
        bsdf: &crate::material::Bsdf,
        frame: &Frame,
        wo_local: Vec3,
        side: f32,
        receiver_diffuse: Option<Vec3>,
    ) -> Option<Vec3> {
        let d = vpl.p - y.p;
        let d2 = d.length_squared();
        if !(d2 > 0.0) {
            return None; // a VPL exactly on y: a set of measure zero, and no direction.
        }
        let w = d / d2.sqrt();
        // The receiver reflects only on the side it is seen from.
        if w.dot(y.ng) * side <= 0.0 {
            return None;
        }
        let cos_y = w.dot(y.ns);
        let (radiated, cos_x, bounded) = match (vpl.uniform, vpl.kind) {
            // Fast paths: a diffuse VPL or an area-emitter VPL radiates the same everywhere on its
            // lit side (flux already folded in).
            (Some(u), VplKind::Surface { wi, .. }) => {
                let cos_x = (-w).dot(vpl.frame.n);
                if (-w).dot(vpl.ng) * wi.dot(vpl.ng) <= 0.0 || cos_x * wi.dot(vpl.frame.n) <= 0.0 {
                    return None;
                }
                (u, cos_x, true)
            }
            (Some(u), VplKind::Emitter { .. }) => {
                let cos_x = (-w).dot(vpl.frame.n);
                if cos_x <= 0.0 {
                    return None;
                }
                (u, cos_x, true)
            }
            (None, VplKind::Emitter { light, delta }) => {
                let e =
                    vpl.flux * scene.lights().lights()[light as usize].emitted_toward(vpl.p, -w);
                if delta {
                    (e, 1.0, false)
                } else {
                    (e, (-w).dot(vpl.frame.n), true)
                }
            }
            (None, VplKind::Surface { bsdf, wi }) => {
                // A VPL lights only the side of its surface the light arrived on: no leaks.
                if (-w).dot(vpl.ng) * wi.dot(vpl.ng) <= 0.0 {
                    return None;
                }
                let f = &vpl.frame;
                let fv = bsdf.eval(f.to_local(-w), f.to_local(wi), TransportMode::Radiance);
                (vpl.flux * fv, (-w).dot(f.n), true)
            }
        };
        if !(radiated.max_element() > 0.0) {
            return None;
        }
        // A diffuse receiver: ρ/π on the side it is seen from, without a frame change.
        let f_y = match receiver_diffuse {
            Some(f) if cos_y * wo_local.z > 0.0 => f,
            Some(_) => return None,
            None => bsdf.eval(wo_local, frame.to_local(w), TransportMode::Radiance),
        };
        if !(f_y.max_element() > 0.0) {
            return None;
        }
        let g = geometric_term(cos_x, cos_y, d2);
        let g = if bounded {
            self.bounded_geometric_term(g)
        } else {
            g
        };
        let value = radiated * f_y * g;
        (value.max_element() > 0.0 && value.is_finite()).then_some(value)
    }
}

/// The lobe choice, direction and roulette numbers of camera-path vertex `depth` (its whole
/// block is read up front, so no branch shifts a later dimension).
#[inline]
fn vertex_samples(stream: &mut SampleStream, depth: u32) -> (f32, glam::Vec2, f32) {
    stream.seek(dim::bounce(depth) + dim::BSDF_LOBE);
    let u_lobe = stream.next_1d();
    let u_dir = stream.next_2d();
    stream.seek(dim::bounce(depth) + dim::ROULETTE);
    (u_lobe, u_dir, stream.next_1d())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_and_residual_partition_the_geometric_term() {
        for (g, b) in [
            (0.5f32, 1.0f32),
            (1.0, 1.0),
            (3.0, 1.0),
            (1e30, 1e-3),
            (1e-12, 1e-6),
        ] {
            let sum = clamp_bound(g, b) + g * residual_weight(g, b);
            assert!((sum - g).abs() <= 1e-6 * g, "g {g} b {b}: {sum}");
        }
        assert_eq!(residual_weight(2.0, f32::INFINITY), 0.0);
        assert_eq!(clamp_bound(2.0, f32::INFINITY), 2.0);
    }

    #[test]
    fn residual_range_is_where_g_can_exceed_b() {
        // At d = range, even with cos θ_h = 1, G = cos_y / d² = b exactly.
        for (cos_y, b) in [(1.0f32, 1e-4f32), (0.3, 2.0), (1e-3, 1e-8)] {
            let r = residual_range(cos_y, b);
            let g = geometric_term(1.0, cos_y, r * r);
            assert!((g - b).abs() <= 1e-5 * b);
            assert!(geometric_term(1.0, cos_y, (1.01 * r) * (1.01 * r)) < b);
        }
    }

    #[test]
    fn automatic_bound_scales_as_inverse_length_squared() {
        let b = automatic_bound(1000.0);
        assert!((automatic_bound(1.0) / b - 1e6).abs() < 1.0);
        assert_eq!(residual_range(1.0, b), 200.0);
    }

    fn cornell(bounding: Bounding, bound: Option<f32>) -> (Scene, InstantRadiosity) {
        let scene = Scene::embedded("cornell-box").unwrap();
        let ir = InstantRadiosity::new(bounding, bound, None, None, &scene).unwrap();
        (scene, ir)
    }

    #[test]
    fn every_bounded_contribution_uses_g_at_most_b() {
        for b in [1e-30f32, 1e-3, 1.0, 1e30, f32::INFINITY] {
            let (_, ir) = cornell(Bounding::Compensated, Some(b));
            for g in [
                0.0f32,
                1e-45,
                1e-20,
                0.5,
                1.0,
                2.0,
                1e20,
                f32::MAX,
                f32::INFINITY,
            ] {
                let gb = ir.bounded_geometric_term(g);
                assert!(gb <= b && gb <= g, "g {g} b {b}: {gb}");
            }
        }
        // And on the pass's VPLs seen from the pass's own VPL positions (creases included):
        // each contribution is at most flux · f_vpl · f_y · b, checked through its G alone.
        let (scene, ir) = cornell(Bounding::Clamped, Some(1e-6));
        let sampler = Sampler::new(crate::sampling::SamplerKind::Sobol, 1, (8, 8));
        let camera = Camera::new(scene.camera(), 8, 8).unwrap();
        let pass = ir.prepare_pass(&scene, &sampler, &camera, 0);
        let mut checked = 0;
        for y in &pass.vpls {
            if !matches!(y.kind, VplKind::Surface { .. }) {
                continue;
            }
            for x in &pass.vpls {
                let d2 = (x.p - y.p).length_squared();
                if d2 > 0.0 {
                    let w = (x.p - y.p) / d2.sqrt();
                    let g = geometric_term(w.dot(x.frame.n), w.dot(y.frame.n), d2);
                    assert!(ir.bounded_geometric_term(g) <= 1e-6);
                    checked += 1;
                }
            }
        }
        assert!(checked > 100, "{checked} pairs");
    }

    #[cfg(debug_assertions)]
    #[test]
    #[should_panic(expected = "geometric term is NaN")]
    fn a_nan_geometric_term_is_caught_in_debug_builds() {
        let (_, ir) = cornell(Bounding::Compensated, Some(1.0));
        ir.bounded_geometric_term(f32::NAN);
    }

    #[test]
    fn a_vpl_exactly_on_the_shaded_point_contributes_nothing_and_no_nan() {
        for bounding in [Bounding::Compensated, Bounding::Unbounded] {
            let (scene, ir) = cornell(bounding, None);
            let camera = Camera::new(scene.camera(), 8, 8).unwrap();
            let y = scene
                .intersect(&camera.generate_ray(glam::Vec2::new(4.0, 6.0)))
                .unwrap();
            let wo = -camera
                .generate_ray(glam::Vec2::new(4.0, 6.0))
                .dir
                .normalize();
            let bsdf = &scene.bsdf_at(&y);
            let frame = Frame::from_normal(y.ns);
            let side = wo.dot(y.ng);
            let n = if side > 0.0 { y.ng } else { -y.ng };
            let tangent = frame.to_world(Vec3::X);
            let vpl_at = |p: Vec3, facing: Vec3| {
                let vpl = Vpl::new(
                    p,
                    facing,
                    facing,
                    facing,
                    Vec3::ONE,
                    VplKind::Surface {
                        bsdf: *bsdf,
                        wi: facing,
                    },
                );
                let c = ir.unoccluded_contribution(
                    &scene,
                    &vpl,
                    &y,
                    bsdf,
                    &frame,
                    frame.to_local(wo),
                    side,
                    None,
                );
                if let Some(c) = c {
                    assert!(c.is_finite() && c.min_element() >= 0.0, "{p}: {c}");
                }
                c
            };
            // Distance 0 has no direction: no contribution, and no 0/0.
            assert!(vpl_at(y.p, n).is_none());
            // From below the spacing of the coordinates (ULP ≈ 6e-5 mm at 500 mm) to 10 mm.
            for d in [1e-30f32, 1e-3, 1e-1, 10.0] {
                // In the surface's own plane both cosines are 0: G = 0, nothing to add.
                assert!(vpl_at(y.p + tangent * d, n).is_none(), "{d}");
                // Facing y from just above: G = 1/d² → min{G, b} = b, finite (d = 1e-30 is
                // absorbed by rounding: distance 0 again). Unbounded, a G that overflowed
                // to ∞ would be left out by the VPL sum's `is_finite` guard.
                let above = vpl_at(y.p + n * d, -n);
                if bounding == Bounding::Compensated && y.p + n * d != y.p {
                    let c = above.expect("a bounded contribution");
                    let f = bsdf.eval(
                        frame.to_local(wo),
                        frame.to_local(n),
                        TransportMode::Radiance,
                    );
                    let f_vpl = bsdf.eval(Vec3::Z, Vec3::Z, TransportMode::Radiance);
                    let most = f * f_vpl * ir.bound();
                    assert!(c.cmple(most * 1.0001).all(), "{d}: {c} > {most}");
                }
            }
        }
    }

    #[test]
    fn geometric_term_limits() {
        assert_eq!(geometric_term(1.0, 1.0, 4.0), 0.25);
        assert_eq!(geometric_term(-1.0, 0.5, 1.0), 0.5);
        assert_eq!(geometric_term(0.0, 1.0, 1e-30), 0.0);
        assert!(geometric_term(1.0, 1.0, 0.0).is_infinite());
    }
}
