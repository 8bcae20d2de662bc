//! The reference path tracer.
//!
//! Estimates L(x₀ → eye) = Σ_{k≥0} β_k [ L_e(x_k) + NEE_k ], unbiased, all bounces:
//!
//! - at each non-specular vertex x_k, next-event estimation picks a light by power and a point on
//!   it, and adds  β_k · f_s(x_k) |cos θ| · L_e / p_light  weighted by the power heuristic against
//!   BSDF sampling;
//! - the BSDF samples the next direction (β_{k+1} = β_k · f |cos| / p); an emitter hit after a
//!   non-specular bounce adds β·L_e with the complementary MIS weight, after a specular bounce (or
//!   directly from the camera) with weight 1, so light reaching the eye through mirrors and glass
//!   (L S* E) and caustics (L S+ D … E, found by BSDF sampling only) are both covered;
//! - Russian roulette ends paths with probability 1 − q, q = min(1, max β·η²), from the third
//!   vertex on, dividing survivors by q: no depth cap biases the estimate. η² is the product of
//!   the (η_t/η_i)² of the refractions so far (pbrt-v4's `etaScale`): radiance-mode refraction
//!   divides β by it on the way into glass and multiplies it back on the way out, so without it
//!   roulette would cut 1 − 1/1.5² = 56 % of the paths inside a glass of index 1.5 for a loss
//!   of throughput they regain. A safety cap of
//!   [`SAFETY_DEPTH`] vertices exists only against pathological loops, and every path it cuts is
//!   counted in the statistics.
//!
//! # Parameters
//! | name        | meaning                                              | default   |
//! |-------------|------------------------------------------------------|-----------|
//! | `max_depth` | optional cap on vertices (biased; for debugging)     | unlimited |

mod lanes;

use super::RayCounts;
use crate::embree::Coherence;
use crate::geometry::{Frame, Ray};
use crate::light::{AreaLight, Light};
use crate::material::{Bsdf, TransportMode};
use crate::sampling::{dimensions as dim, SampleStream};
use crate::scene::{Scene, SurfaceHit};
use crate::simd;
use glam::{Vec2, Vec3};
use lanes::{DiffuseInputs, DiffuseOutputs};

/// Paths a wavefront advances together ([`PathTracer::radiance_wavefront`]): one of Embree's
/// 16-wide packets.
pub const WAVEFRONT: usize = 16;
const _: () = assert!(
    WAVEFRONT == 16,
    "the wavefront's rays are one 16-wide Embree packet"
);

/// Vertices after which a path is cut even if roulette has not ended it; counted when it happens.
pub const SAFETY_DEPTH: u32 = 1024;

/// Russian roulette starts after this many vertices (pbrt's choice: the first bounces carry most
/// of the energy and are cheap to keep).
const ROULETTE_START: u32 = 2;

/// Unbiased path tracer with next-event estimation and multiple importance sampling.
#[derive(Clone, Debug)]
pub struct PathTracer {
    max_depth: Option<u32>,
}

/// The power heuristic with β = 2 (Veach): w_a = p_a² / (p_a² + p_b²).
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let (a, b) = (pdf_a * pdf_a, pdf_b * pdf_b);
    if a.is_infinite() {
        return 1.0;
    }
    if a + b > 0.0 {
        a / (a + b)
    } else {
        0.0
    }
}

impl PathTracer {
    /// A path tracer; `max_depth` caps the number of vertices (None: Russian roulette only).
    pub fn new(max_depth: Option<u32>) -> Self {
        PathTracer { max_depth }
    }

    /// What the integrator does on `scene`.
    pub fn plan(&self, scene: &Scene) -> String {
        let f = scene.features();
        format!(
            "path tracing, NEE+MIS over {} lights, {}, {}",
            scene.lights().lights().len(),
            if f.specular {
                "specular chains"
            } else {
                "no specular materials"
            },
            match self.max_depth {
                Some(d) => format!("depth capped at {d} (biased)"),
                None => "Russian roulette from vertex 3".to_string(),
            }
        )
    }

    /// Radiance arriving along `ray` at the camera.
    ///
    /// Compiled twice, for baseline x86-64 and for AVX2 + FMA, and chosen at run time
    /// ([`crate::simd`]); both give bitwise the same value. The render loop traces whole rows
    /// with [`PathTracer::radiance_wavefront`] instead; this is the path alone, the definition
    /// the wavefront is tested against.
    #[inline(always)]
    pub fn radiance(
        &self,
        scene: &Scene,
        ray: Ray,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> Vec3 {
        simd::with_avx2_fma(
            #[inline(always)]
            || self.trace(scene, ray, stream, counts),
        )
    }

    /// Radiance along every ray of `rays` (`out[i]` for `rays[i]`, sampled by `streams[i]`): the
    /// paths advance as a wavefront of 16 lanes (`WAVEFRONT`), a finished path's lane taking the
    /// next ray at once, and each step's bounce rays and shadow segments go to Embree as one
    /// incoherent 16-wide packet each (the shadow packet holds the vertices that sampled a
    /// light); the camera rays, 16 consecutive ones at a time, as a coherent packet ahead of the
    /// lanes. Every path's estimator is [`PathTracer::radiance`]'s, operation for operation;
    /// its values are bitwise the same where Embree's 16-wide kernels give its single-ray
    /// kernel's hits, as Debian 12's Embree 3.13.5 does on the tested scenes (test below).
    /// Packets run with FTZ/DAZ and single rays without, and exact ties between overlapping
    /// triangles may be broken differently (the coherent kernel does on the stiff suite's
    /// coincident faces: `degenerate-triangles`), so another library or scene need not
    /// give the same bits; a pixel's value still depends only on the pass, the row and the
    /// scene, not on the thread count. Only as many paths as the shortest of the three slices
    /// holds are traced.
    #[inline(always)]
    pub fn radiance_wavefront(
        &self,
        scene: &Scene,
        rays: &[Ray],
        streams: &mut [SampleStream],
        counts: &mut RayCounts,
        out: &mut [Vec3],
    ) {
        // AVX-512 where the CPU has it: the lanes' loop then runs 16 lanes per instruction.
        simd::with_avx2_fma(
            #[inline(always)]
            || {
                simd::with_avx512_if(
                    true,
                    #[inline(always)]
                    || self.wavefront(scene, rays, streams, counts, out),
                )
            },
        )
    }

    /// The loop of [`PathTracer::radiance_wavefront`].
    #[inline(always)]
    fn wavefront(
        &self,
        scene: &Scene,
        rays: &[Ray],
        streams: &mut [SampleStream],
        counts: &mut RayCounts,
        out: &mut [Vec3],
    ) {
        const FREE: usize = usize::MAX;
        let limit = self.depth_limit();
        let n = rays.len().min(streams.len()).min(out.len());
        if limit == 0 {
            out[..n].fill(Vec3::ZERO);
            return;
        }
        let mut next = 0;
        let mut slot = [FREE; WAVEFRONT];
        let mut paths = [CameraPath::new(Ray::new(Vec3::ZERO, Vec3::Z)); WAVEFRONT];
        let mut packet = crate::embree::Packet16::new();
        // The camera rays' hits, 16 rays at a time ahead of the lanes that take them: rays of
        // neighbouring pixels, traced with Embree's coherence hint, which makes them 3.2× as
        // fast on the Cornell box and 1.8× on a million triangles (`Coherence`), while the
        // lanes' bounces stay incoherent packets.
        let mut camera_hits = [None; WAVEFRONT];
        loop {
            // The step's vertices: `lane_of[j]` is the lane of the j-th. First the lanes whose
            // paths go on (their rays are the step's packet), then the free lanes refilled in
            // lane order (deterministic), a refilled lane's hit its camera ray's. Both lists
            // are built without a branch per lane: whether a lane is free is as unpredictable
            // as whether its path ended, and the branches on it were the wavefront's hottest
            // lines in perf.
            let mut lane_of = [0usize; WAVEFRONT];
            let mut wave = [Ray::new(Vec3::ZERO, Vec3::Z); WAVEFRONT];
            let mut free = [0usize; WAVEFRONT];
            let (mut w, mut f) = (0, 0);
            for l in 0..WAVEFRONT {
                let busy = slot[l] != FREE;
                lane_of[w] = l;
                wave[w] = paths[l].ray;
                free[f] = l;
                w += busy as usize;
                f += !busy as usize;
            }
            let mut hits = [None; WAVEFRONT];
            if w > 0 {
                counts.closest += w as u64;
                scene.intersect16(
                    &mut packet,
                    &wave[..w],
                    &mut hits[..w],
                    Coherence::Incoherent,
                );
            }
            let mut m = w;
            for &l in &free[..f] {
                if next == n {
                    break;
                }
                if next % WAVEFRONT == 0 {
                    let end = n.min(next + WAVEFRONT);
                    counts.closest += (end - next) as u64;
                    scene.intersect16(
                        &mut packet,
                        &rays[next..end],
                        &mut camera_hits[..end - next],
                        Coherence::Coherent,
                    );
                }
                slot[l] = next;
                paths[l] = CameraPath::new(rays[next]);
                hits[m] = camera_hits[next % WAVEFRONT];
                lane_of[m] = l;
                next += 1;
                m += 1;
            }
            if m == 0 {
                break;
            }
            let mut segments = [Ray::new(Vec3::ZERO, Vec3::Z); WAVEFRONT];
            let mut through = [Vec3::ZERO; WAVEFRONT];
            let mut segment_lane = [0usize; WAVEFRONT];
            let mut k = 0;
            let mut ends = [true; WAVEFRONT];
            // Diffuse vertices go to the lanes (`lanes`), `diffuse_of[d]` the wave index of the
            // d-th; every other vertex through the scalar one.
            let mut diffuse = DiffuseInputs::EMPTY;
            let mut diffuse_of = [0usize; WAVEFRONT];
            let mut d = 0;
            for j in 0..m {
                let l = lane_of[j];
                let Some(hit) = &hits[j] else {
                    continue;
                };
                let path = &mut paths[l];
                let stream = &mut streams[slot[l]];
                if let Some(lane) = diffuse_lane(scene, path, hit, stream) {
                    path.add_emitted(scene, hit, -path.ray.dir.normalize());
                    lane.fill(&mut diffuse, d, path, hit);
                    diffuse_of[d] = j;
                    d += 1;
                    continue;
                }
                let step = self.vertex(scene, path, hit, stream, counts);
                if let Some(light) = step.light {
                    segments[k] = light.segment;
                    through[k] = light.value;
                    segment_lane[k] = l;
                    k += 1;
                }
                ends[j] = !step.continues || path.depth >= limit;
            }
            if d > 0 {
                let mut done = DiffuseOutputs::EMPTY;
                lanes::diffuse_vertices(&diffuse, &mut done);
                for (i, &j) in diffuse_of[..d].iter().enumerate() {
                    let l = lane_of[j];
                    let path = &mut paths[l];
                    if done.has_light[i] {
                        counts.shadow += 1;
                        segments[k] =
                            Ray::segment(done.segment_origin.get(i), done.segment_end.get(i));
                        through[k] = done.light_value.get(i);
                        segment_lane[k] = l;
                        k += 1;
                    }
                    if done.continues[i] {
                        path.beta = done.beta.get(i);
                        let next = Ray::new(done.origin.get(i), done.dir.get(i));
                        self.advance(path, counts, diffuse.p.get(i), (false, done.pdf[i]), next);
                    }
                    ends[j] = !done.continues[i] || path.depth >= limit;
                }
            }
            let mut occluded = [false; WAVEFRONT];
            if k > 0 {
                scene.occluded16(&mut packet, &segments[..k], &mut occluded[..k]);
            }
            for i in 0..k {
                if !occluded[i] {
                    paths[segment_lane[i]].radiance += through[i];
                }
            }
            // Every busy lane's estimate so far goes to its output, the last write of a path
            // being its final value; a lane whose path ended is freed. No branch per lane.
            for j in 0..m {
                let l = lane_of[j];
                out[slot[l]] = paths[l].radiance;
                slot[l] = if ends[j] { FREE } else { slot[l] };
            }
        }
    }

    /// The estimator of [`PathTracer::radiance`]: the path's vertices one after another, each
    /// vertex's shadow segment traced as soon as [`PathTracer::vertex`] asks for it.
    #[inline(always)]
    fn trace(
        &self,
        scene: &Scene,
        ray: Ray,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> Vec3 {
        let mut path = CameraPath::new(ray);
        while path.depth < self.depth_limit() {
            counts.closest += 1;
            let Some(hit) = scene.intersect(&path.ray) else {
                break;
            };
            let step = self.vertex(scene, &mut path, &hit, stream, counts);
            if let Some(light) = step.light {
                if !scene.occluded(&light.segment) {
                    path.radiance += light.value;
                }
            }
            if !step.continues {
                break;
            }
        }
        path.radiance
    }

    /// Vertices after which a path ends: the cap, or [`SAFETY_DEPTH`].
    #[inline(always)]
    fn depth_limit(&self) -> u32 {
        self.max_depth.unwrap_or(SAFETY_DEPTH).min(SAFETY_DEPTH)
    }

    /// One vertex of the estimator at `hit`, the closest hit of `path.ray`: the emitted radiance
    /// (added to `path.radiance`), next-event estimation (returned as the term its shadow
    /// segment lets through, for the caller to trace and add before the next vertex, so packets
    /// of many paths' segments can be traced together), BSDF sampling and roulette (`path`
    /// becomes the next vertex's, or the step says the path ends).
    #[inline(always)]
    fn vertex(
        &self,
        scene: &Scene,
        path: &mut CameraPath,
        hit: &SurfaceHit,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> VertexStep {
        let lights = scene.lights();
        let depth = path.depth;
        let mut step = VertexStep {
            light: None,
            continues: false,
        };
        let wo_world = -path.ray.dir.normalize();
        path.add_emitted(scene, hit, wo_world);

        // Each decision reads its own fixed dimension of this vertex's block, so no branch
        // shifts a dimension; a vertex that takes no decision (a mirror before roulette
        // starts) draws nothing.
        let mut bounce = BounceValues::new(dim::bounce(depth));
        let bsdf = &scene.bsdf_at(hit);
        let frame = Frame::from_normal(hit.ns);
        let wo = frame.to_local(wo_world);

        // ---- next-event estimation ------------------------------------------------------------
        if bsdf.has_non_delta() {
            if let Some((li, pmf, _)) = lights.sample(bounce.value(stream, dim::LIGHT_CHOICE)) {
                let light = &lights.lights()[li];
                let u_light = bounce.pair(stream, dim::LIGHT_POSITION);
                if let Some(ls) = light.sample_li(hit.p, u_light) {
                    // Reflection only on the side of the geometric normal the viewer is on.
                    let same_side = ls.wi.dot(hit.ng) * wo_world.dot(hit.ng) > 0.0;
                    if same_side && ls.pdf > 0.0 && ls.value.max_element() > 0.0 {
                        let wi = frame.to_local(ls.wi);
                        let f = bsdf.eval(wo, wi, TransportMode::Radiance) * wi.z.abs();
                        if f.max_element() > 0.0 {
                            let n_light = if light.is_delta() { None } else { Some(ls.n) };
                            counts.shadow += 1;
                            let light_pdf = pmf * ls.pdf;
                            let w = if ls.delta {
                                1.0
                            } else {
                                power_heuristic(light_pdf, bsdf.pdf(wo, wi))
                            };
                            step.light = Some(LightThrough {
                                segment: Ray::shadow(hit.p, hit.ng, ls.p, n_light),
                                value: path.beta * f * ls.value * (w / light_pdf),
                            });
                        }
                    }
                }
            }
        }

        // ---- BSDF sampling --------------------------------------------------------------------
        let inputs = bsdf.sample_inputs();
        let u_lobe = if inputs.lobe {
            bounce.value(stream, dim::BSDF_LOBE)
        } else {
            0.0
        };
        let u_direction = if inputs.direction {
            bounce.pair(stream, dim::BSDF_DIRECTION)
        } else {
            Vec2::ZERO
        };
        let Some(bs) = bsdf.sample(wo, u_lobe, u_direction, TransportMode::Radiance) else {
            return step;
        };
        let wi_world = frame.to_world(bs.wi);
        // Non-transmissive lobes must stay on the viewer's side of the true surface.
        if !bs.delta && wi_world.dot(hit.ng) * wo_world.dot(hit.ng) <= 0.0 {
            return step;
        }
        path.beta *= bs.weight;
        if bs.delta {
            path.eta_squared *= bsdf.refraction_eta_squared(wo, bs.wi);
        }
        if !(path.beta.max_element() > 0.0) || !path.beta.is_finite() {
            return step;
        }

        // ---- Russian roulette -----------------------------------------------------------------
        if depth >= ROULETTE_START {
            let q = (path.beta * path.eta_squared).max_element().min(1.0);
            if bounce.value_alone(stream, dim::ROULETTE) >= q {
                return step;
            }
            path.beta /= q;
        }
        let next = Ray::spawn(hit.p, hit.ng, wi_world);
        self.advance(path, counts, hit.p, (bs.delta, bs.pdf), next);
        step.continues = true;
        step
    }

    /// `path` goes on from its vertex at `p` along `ray`, sampled there with density `pdf` (a
    /// delta lobe's if `specular`), its throughput already updated: the vertex's state for the
    /// MIS weight of an emitter hit next, and the count of paths the safety cap cuts. The one
    /// continuation of the scalar vertex and the lanes.
    #[inline(always)]
    fn advance(
        &self,
        path: &mut CameraPath,
        counts: &mut RayCounts,
        p: Vec3,
        (specular, pdf): (bool, f32),
        ray: Ray,
    ) {
        path.previous_specular = specular;
        path.previous_pdf = pdf;
        path.previous_p = p;
        if path.depth + 1 == self.depth_limit() && self.max_depth.is_none() {
            counts.capped_paths += 1;
        }
        path.ray = ray;
        path.depth += 1;
    }
}

/// A vertex the lanes can take ([`lanes::diffuse_vertices`]): a Lambertian surface (its albedo
/// textured or not) whose bounce block the sampler gives at once, the light chosen for it an
/// area light.
struct DiffuseLane<'a> {
    albedo: Vec3,
    values: [f32; 8],
    light: &'a AreaLight,
    pmf: f32,
}

/// The [`DiffuseLane`] of `path`'s vertex at `hit`, if it is one.
#[inline(always)]
fn diffuse_lane<'a>(
    scene: &'a Scene,
    path: &CameraPath,
    hit: &SurfaceHit,
    stream: &SampleStream,
) -> Option<DiffuseLane<'a>> {
    let Bsdf::Diffuse(diffuse) = scene.bsdf_at(hit) else {
        return None;
    };
    let albedo = diffuse.albedo;
    let values = stream.block8_wide(dim::bounce(path.depth))?;
    let lights = scene.lights();
    let (li, pmf, _) = lights.sample(values[dim::LIGHT_CHOICE as usize])?;
    match &lights.lights()[li] {
        Light::Area(light) => Some(DiffuseLane {
            albedo,
            values,
            light,
            pmf,
        }),
        _ => None,
    }
}

impl DiffuseLane<'_> {
    /// Writes this vertex into lane `d` of `inputs`.
    #[inline(always)]
    fn fill(&self, inputs: &mut DiffuseInputs, d: usize, path: &CameraPath, hit: &SurfaceHit) {
        inputs.dir.set(d, path.ray.dir);
        inputs.p.set(d, hit.p);
        inputs.ng.set(d, hit.ng);
        inputs.ns.set(d, hit.ns);
        inputs.albedo.set(d, self.albedo);
        inputs.beta.set(d, path.beta);
        inputs.eta_squared[d] = path.eta_squared;
        inputs.roulette[d] = path.depth >= ROULETTE_START;
        for (offset, value) in self.values.iter().enumerate() {
            inputs.u[offset][d] = *value;
        }
        inputs.set_light(d, self.light, self.pmf);
    }
}

/// What a camera path carries from one vertex to the next.
#[derive(Clone, Copy, Debug)]
struct CameraPath {
    /// The ray to the next vertex.
    ray: Ray,
    /// The estimate so far.
    radiance: Vec3,
    /// Throughput β.
    beta: Vec3,
    /// State of the previous vertex, for the MIS weight of an emitter hit by BSDF sampling.
    previous_specular: bool,
    previous_pdf: f32,
    previous_p: Vec3,
    /// η² of the refractions so far, for roulette (see the module doc).
    eta_squared: f32,
    /// Vertices so far.
    depth: u32,
}

impl CameraPath {
    /// Adds the radiance `hit` emits toward `wo_world` (one-sided, along the geometric normal),
    /// weighted against the previous vertex's light sample by MIS.
    #[inline(always)]
    fn add_emitted(&mut self, scene: &Scene, hit: &SurfaceHit, wo_world: Vec3) {
        let material = scene.material(hit.material);
        if material.is_emissive() && wo_world.dot(hit.ng) > 0.0 {
            let lights = scene.lights();
            let le = material.emission;
            let weight = if self.previous_specular {
                1.0
            } else {
                match lights.light_of_triangle(hit.triangle) {
                    Some(li) => {
                        let light_pdf =
                            lights.pmf(li) * lights.lights()[li].pdf_li(self.previous_p, hit.p);
                        power_heuristic(self.previous_pdf, light_pdf)
                    }
                    None => 1.0,
                }
            };
            self.radiance += self.beta * le * weight;
        }
    }

    #[inline(always)]
    fn new(ray: Ray) -> Self {
        CameraPath {
            ray,
            radiance: Vec3::ZERO,
            beta: Vec3::ONE,
            previous_specular: true,
            previous_pdf: 0.0,
            previous_p: ray.origin,
            eta_squared: 1.0,
            depth: 0,
        }
    }
}

/// Next-event estimation's term at a vertex: `value` reaches the path if `segment` is clear.
#[derive(Clone, Copy, Debug)]
struct LightThrough {
    segment: Ray,
    value: Vec3,
}

/// What [`PathTracer::vertex`] leaves to its caller.
struct VertexStep {
    /// The light sample's shadow segment and term, if it has one.
    light: Option<LightThrough>,
    /// Whether the path goes on (its ray is the next vertex's).
    continues: bool,
}

/// The sampler values of one vertex's bounce block (dimensions `first ..= first + 7`, see
/// [`dim`]): all eight at once where the sampler has that form ([`SampleStream::block8`]: a
/// diffuse vertex reads five or six of them, and the eight take about 114 instructions against
/// about 60 for each value drawn alone, docs/performance.md "Twelfth round"), else one by one as
/// they are needed. Either way a value is bitwise that of its dimension.
struct BounceValues {
    first: u32,
    /// `None` until the first [`BounceValues::value`]; then the block, if the sampler has it.
    block: Option<Option<[f32; 8]>>,
}

impl BounceValues {
    #[inline(always)]
    fn new(first: u32) -> Self {
        BounceValues { first, block: None }
    }

    /// The value at `offset` of the block, computing the block at the first call.
    #[inline(always)]
    fn value(&mut self, stream: &mut SampleStream, offset: u32) -> f32 {
        match *self.block.get_or_insert_with(|| stream.block8(self.first)) {
            Some(values) => values[offset as usize],
            None => self.draw(stream, offset),
        }
    }

    /// The values at `offset` and `offset + 1`, as a point in [0, 1)².
    #[inline(always)]
    fn pair(&mut self, stream: &mut SampleStream, offset: u32) -> Vec2 {
        Vec2::new(self.value(stream, offset), self.value(stream, offset + 1))
    }

    /// The value at `offset`, from the block if it was computed, else drawn alone: a vertex that
    /// needs only this one (roulette after a mirror) does not pay for eight.
    #[inline(always)]
    fn value_alone(&mut self, stream: &mut SampleStream, offset: u32) -> f32 {
        match self.block {
            Some(Some(values)) => values[offset as usize],
            _ => self.draw(stream, offset),
        }
    }

    #[inline(always)]
    fn draw(&self, stream: &mut SampleStream, offset: u32) -> f32 {
        stream.seek(self.first + offset);
        stream.next_1d()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::light::{PointLightDesc, SpotLightDesc};
    use crate::sampling::{Sampler, SamplerKind};

    /// The scenes of the wavefront test: the Cornell box (every vertex in the lanes but the
    /// light's), the same lit also by a point and a spot light (their choices leave the lanes),
    /// and the mirror-and-glass, Phong and textured boxes (mixed lanes and scalar vertices).
    fn wavefront_scenes() -> Vec<Scene> {
        // Inside the box (about 550 units wide), each about as powerful as its area light, so
        // that light choices often fall on them.
        let mut lit = crate::scene::load::load_embedded("cornell-box").unwrap();
        lit.point_lights.push(PointLightDesc {
            position: Vec3::new(278.0, 500.0, 279.5),
            intensity: Vec3::new(40_000.0, 30_000.0, 15_000.0),
        });
        lit.spot_lights.push(SpotLightDesc {
            position: Vec3::new(100.0, 540.0, 400.0),
            target: Vec3::new(200.0, 0.0, 250.0),
            intensity: Vec3::new(90_000.0, 70_000.0, 40_000.0),
            cone_angle_degrees: 50.0,
            falloff_start_degrees: 30.0,
        });
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let mut scenes = vec![
            Scene::embedded("cornell-box").unwrap(),
            Scene::new(lit).unwrap(),
        ];
        for name in ["cornell-specular", "cornell-glossy", "textured"] {
            scenes.push(Scene::load(&dir.join(name)).unwrap());
        }
        scenes
    }

    /// The wavefront gives every path bitwise the value and the ray counts that the path traced
    /// alone gets ([`PathTracer::radiance`]), for wavefronts shorter and longer than its lanes,
    /// with and without a depth cap (whose capped paths are counted alike). The lanes' own
    /// arithmetic is the scalar vertex's by construction; the hits are bitwise the same only
    /// because Embree's 16-wide kernels (coherent for the camera rays, incoherent for the
    /// bounces) give its single-ray kernel's hits, as Debian 12's
    /// Embree 3.13.5 does (`embree::tests::packets_of_16_equal_single_rays` prints how many of
    /// its hits agree bitwise, and asserts only the same triangles and t to 1e-5): a library
    /// whose kernels round differently fails here.
    #[test]
    fn the_wavefront_is_each_path_alone() {
        let mut lit_runs = 0;
        for scene in wavefront_scenes() {
            let (w, h) = (24u32, 20u32);
            let camera = Camera::new(scene.camera(), w, h).unwrap();
            let sampler = Sampler::new(SamplerKind::Sobol, 7, (w, h));
            for (tracer, n) in [
                (PathTracer::new(None), w * h),
                (PathTracer::new(None), 1),
                (PathTracer::new(None), WAVEFRONT as u32 + 1),
                (PathTracer::new(None), 3 * WAVEFRONT as u32 + 5),
                (PathTracer::new(Some(3)), w * h),
                (PathTracer::new(Some(0)), 5),
            ] {
                for index in [0u32, 5] {
                    let mut rays = Vec::new();
                    let mut streams = Vec::new();
                    for i in 0..n {
                        let (x, y) = (i % w, (i / w) % h);
                        let mut stream = sampler.pixel_sample(x, y, index);
                        stream.seek(dim::FILM);
                        let film = Vec2::new(x as f32, y as f32) + stream.next_2d();
                        rays.push(camera.generate_ray(film));
                        streams.push(stream);
                    }
                    let mut alone = RayCounts::default();
                    let expected: Vec<Vec3> = rays
                        .iter()
                        .zip(streams.clone().iter_mut())
                        .map(|(ray, stream)| tracer.radiance(&scene, *ray, stream, &mut alone))
                        .collect();
                    let mut together = RayCounts::default();
                    let mut out = vec![Vec3::NAN; rays.len()];
                    tracer.radiance_wavefront(&scene, &rays, &mut streams, &mut together, &mut out);
                    for (i, (a, b)) in out.iter().zip(&expected).enumerate() {
                        assert_eq!(
                            a.to_array().map(f32::to_bits),
                            b.to_array().map(f32::to_bits),
                            "{}: path {i} of {n}: {a} against {b}",
                            scene.name()
                        );
                    }
                    assert_eq!(together, alone, "{}", scene.name());
                    if expected.iter().any(|v| v.max_element() > 0.0) && n > 1 {
                        lit_runs += 1;
                    }
                }
            }
        }
        // Not all black: the comparison compared light.
        assert!(lit_runs >= 30, "{lit_runs}");
    }

    #[test]
    fn power_heuristic_limits() {
        assert_eq!(power_heuristic(1.0, 0.0), 1.0);
        assert_eq!(power_heuristic(0.0, 1.0), 0.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
        assert!((power_heuristic(1.0, 1.0) - 0.5).abs() < 1e-7);
        assert!((power_heuristic(2.0, 1.0) + power_heuristic(1.0, 2.0) - 1.0).abs() < 1e-6);
        assert_eq!(power_heuristic(f32::INFINITY, 1.0), 1.0);
    }
}
