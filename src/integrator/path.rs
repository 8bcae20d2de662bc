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

use super::RayCounts;
use crate::geometry::{Frame, Ray};
use crate::material::TransportMode;
use crate::sampling::{dimensions as dim, SampleStream};
use crate::scene::Scene;
use crate::simd;
use glam::{Vec2, Vec3};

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
    /// ([`crate::simd`]); both give bitwise the same value. Inlined into the render loop, itself
    /// AVX2 code, so no baseline layer sits between the two; the path's own trampoline stays one
    /// call per camera sample (the compiler keeps it out of line).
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

    /// The estimator of [`PathTracer::radiance`].
    #[inline(always)]
    fn trace(
        &self,
        scene: &Scene,
        mut ray: Ray,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> Vec3 {
        let lights = scene.lights();
        let depth_limit = self.max_depth.unwrap_or(SAFETY_DEPTH).min(SAFETY_DEPTH);
        let mut radiance = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        // State of the previous vertex, for the MIS weight of an emitter hit by BSDF sampling.
        let mut previous_specular = true;
        let mut previous_pdf = 0.0f32;
        let mut previous_p = ray.origin;
        // η² of the refractions so far, for roulette (see the module doc).
        let mut eta_squared = 1.0f32;

        for depth in 0..depth_limit {
            // ---- trace ------------------------------------------------------------------
            counts.closest += 1;
            let Some(hit) = scene.intersect(&ray) else {
                break;
            };
            let material = scene.material(hit.material);
            let wo_world = -ray.dir.normalize();

            // ---- emitted radiance (one-sided, along the geometric normal) ------------------
            if material.is_emissive() && wo_world.dot(hit.ng) > 0.0 {
                let le = material.emission;
                let weight = if previous_specular {
                    1.0
                } else {
                    match lights.light_of_triangle(hit.triangle) {
                        Some(li) => {
                            let light_pdf =
                                lights.pmf(li) * lights.lights()[li].pdf_li(previous_p, hit.p);
                            power_heuristic(previous_pdf, light_pdf)
                        }
                        None => 1.0,
                    }
                };
                radiance += beta * le * weight;
            }

            // Each decision reads its own fixed dimension of this vertex's block, so no branch
            // shifts a dimension; a vertex that takes no decision (a mirror before roulette
            // starts) draws nothing.
            let mut bounce = BounceValues::new(dim::bounce(depth));
            let bsdf = &scene.bsdf_at(&hit);
            let frame = Frame::from_normal(hit.ns);
            let wo = frame.to_local(wo_world);

            // ---- next-event estimation ------------------------------------------------------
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
                                if !scene.occluded(&Ray::shadow(hit.p, hit.ng, ls.p, n_light)) {
                                    let light_pdf = pmf * ls.pdf;
                                    let w = if ls.delta {
                                        1.0
                                    } else {
                                        power_heuristic(light_pdf, bsdf.pdf(wo, wi))
                                    };
                                    radiance += beta * f * ls.value * (w / light_pdf);
                                }
                            }
                        }
                    }
                }
            }

            // ---- BSDF sampling ----------------------------------------------------------------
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
                break;
            };
            let wi_world = frame.to_world(bs.wi);
            // Non-transmissive lobes must stay on the viewer's side of the true surface.
            if !bs.delta && wi_world.dot(hit.ng) * wo_world.dot(hit.ng) <= 0.0 {
                break;
            }
            beta *= bs.weight;
            if bs.delta {
                eta_squared *= bsdf.refraction_eta_squared(wo, bs.wi);
            }
            if !(beta.max_element() > 0.0) || !beta.is_finite() {
                break;
            }
            previous_specular = bs.delta;
            previous_pdf = bs.pdf;
            previous_p = hit.p;

            // ---- Russian roulette -------------------------------------------------------------
            if depth >= ROULETTE_START {
                let q = (beta * eta_squared).max_element().min(1.0);
                if bounce.value_alone(stream, dim::ROULETTE) >= q {
                    break;
                }
                beta /= q;
            }
            if depth + 1 == depth_limit && self.max_depth.is_none() {
                counts.capped_paths += 1;
            }
            ray = Ray::spawn(hit.p, hit.ng, wi_world);
        }
        radiance
    }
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
