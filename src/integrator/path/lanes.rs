//! The path tracer's vertex at a diffuse surface (a Lambertian BSDF, its albedo textured or
//! not, the light sampled an area light) for all such lanes of a wavefront at once, structure
//! of arrays.
//!
//! Why: the scalar vertex ([`super::PathTracer::vertex`]) ran about 1 070 instructions per vertex
//! outside Embree on the Cornell box, most of them float arithmetic that every lane repeats:
//! the shading frame, the light sample's density and shadow segment, the BSDF's cosine sample,
//! roulette and the next ray's origin. Here that arithmetic is one loop over the lanes whose
//! body calls the very functions the scalar vertex calls, branch-free (every `Option` turned
//! into a mask), so the compiler turns it into vector code across the lanes (16 per AVX-512
//! instruction where the wavefront runs in AVX-512) while each lane's values stay bitwise the
//! scalar vertex's: the same IEEE operations in the same order.
//!
//! The gathers that the lanes cannot share (the hit record, the material, the light choice and
//! its triangle, the sampler's bounce block) stay in scalar code around the loop.

use super::{power_heuristic, WAVEFRONT};
use crate::geometry::{offset_ray_origin_by_axis, Frame};
use crate::light::AreaLight;
use crate::material::{Bsdf, Diffuse, TransportMode};
use crate::sampling::dimensions as dim;
use glam::{Vec2, Vec3};

/// Three coordinates of [`WAVEFRONT`] lanes.
#[derive(Clone, Copy, Debug)]
pub(super) struct Lanes3 {
    pub x: [f32; WAVEFRONT],
    pub y: [f32; WAVEFRONT],
    pub z: [f32; WAVEFRONT],
}

impl Lanes3 {
    pub const ZERO: Lanes3 = Lanes3 {
        x: [0.0; WAVEFRONT],
        y: [0.0; WAVEFRONT],
        z: [0.0; WAVEFRONT],
    };

    #[inline(always)]
    pub fn get(&self, j: usize) -> Vec3 {
        Vec3::new(self.x[j], self.y[j], self.z[j])
    }

    #[inline(always)]
    pub fn set(&mut self, j: usize, v: Vec3) {
        self.x[j] = v.x;
        self.y[j] = v.y;
        self.z[j] = v.z;
    }
}

/// What the diffuse vertices of a wavefront start from, lane `j` for the `j`-th such vertex.
#[derive(Clone, Copy, Debug)]
pub(super) struct DiffuseInputs {
    /// The direction of the ray that arrived (unnormalised).
    pub dir: Lanes3,
    /// The hit: position, unit geometric and shading normals.
    pub p: Lanes3,
    pub ng: Lanes3,
    pub ns: Lanes3,
    /// Albedo ρ.
    pub albedo: Lanes3,
    /// Throughput β and the refractions' η² so far.
    pub beta: Lanes3,
    pub eta_squared: [f32; WAVEFRONT],
    /// Whether roulette plays at this vertex.
    pub roulette: [bool; WAVEFRONT],
    /// The bounce block's values (dimension offsets of [`dim`]), by offset.
    pub u: [[f32; WAVEFRONT]; 8],
    /// The chosen area light's vertices, unit normal, area and radiance, and its choice
    /// probability.
    pub light_p0: Lanes3,
    pub light_p1: Lanes3,
    pub light_p2: Lanes3,
    pub light_n: Lanes3,
    pub light_area: [f32; WAVEFRONT],
    pub light_le: Lanes3,
    pub light_pmf: [f32; WAVEFRONT],
}

impl DiffuseInputs {
    pub const EMPTY: DiffuseInputs = DiffuseInputs {
        dir: Lanes3::ZERO,
        p: Lanes3::ZERO,
        ng: Lanes3::ZERO,
        ns: Lanes3::ZERO,
        albedo: Lanes3::ZERO,
        beta: Lanes3::ZERO,
        eta_squared: [0.0; WAVEFRONT],
        roulette: [false; WAVEFRONT],
        u: [[0.0; WAVEFRONT]; 8],
        light_p0: Lanes3::ZERO,
        light_p1: Lanes3::ZERO,
        light_p2: Lanes3::ZERO,
        light_n: Lanes3::ZERO,
        light_area: [0.0; WAVEFRONT],
        light_le: Lanes3::ZERO,
        light_pmf: [0.0; WAVEFRONT],
    };

    /// Lane `j`'s chosen light.
    #[inline(always)]
    pub fn set_light(&mut self, j: usize, light: &AreaLight, pmf: f32) {
        let [p0, p1, p2] = light.vertices;
        self.light_p0.set(j, p0);
        self.light_p1.set(j, p1);
        self.light_p2.set(j, p2);
        self.light_n.set(j, light.normal);
        self.light_area[j] = light.area;
        self.light_le.set(j, light.le);
        self.light_pmf[j] = pmf;
    }
}

/// What the diffuse vertices leave: the light sample's shadow segment (its two offset ends)
/// and term, and the next ray with its throughput and density.
#[derive(Clone, Copy, Debug)]
pub(super) struct DiffuseOutputs {
    pub has_light: [bool; WAVEFRONT],
    pub segment_origin: Lanes3,
    pub segment_end: Lanes3,
    pub light_value: Lanes3,
    pub continues: [bool; WAVEFRONT],
    pub beta: Lanes3,
    pub pdf: [f32; WAVEFRONT],
    pub origin: Lanes3,
    pub dir: Lanes3,
}

impl DiffuseOutputs {
    pub const EMPTY: DiffuseOutputs = DiffuseOutputs {
        has_light: [false; WAVEFRONT],
        segment_origin: Lanes3::ZERO,
        segment_end: Lanes3::ZERO,
        light_value: Lanes3::ZERO,
        continues: [false; WAVEFRONT],
        beta: Lanes3::ZERO,
        pdf: [0.0; WAVEFRONT],
        origin: Lanes3::ZERO,
        dir: Lanes3::ZERO,
    };
}

/// Every lane of `inputs` through the scalar vertex's next-event estimation, BSDF sampling and
/// roulette at a diffuse surface (the lanes past the caller's count compute garbage, unused).
#[inline(always)]
pub(super) fn diffuse_vertices(inputs: &DiffuseInputs, out: &mut DiffuseOutputs) {
    for j in 0..WAVEFRONT {
        let dir = inputs.dir.get(j);
        let p = inputs.p.get(j);
        let ng = inputs.ng.get(j);
        let bsdf = Bsdf::Diffuse(Diffuse::new(inputs.albedo.get(j)));
        let beta = inputs.beta.get(j);
        let u = |offset: u32| inputs.u[offset as usize][j];
        let wo_world = -dir.normalize();
        let frame = Frame::from_normal(inputs.ns.get(j));
        let wo = frame.to_local(wo_world);

        // ---- next-event estimation (the scalar vertex's, for an area light) ----------------
        let light = AreaLight {
            vertices: [
                inputs.light_p0.get(j),
                inputs.light_p1.get(j),
                inputs.light_p2.get(j),
            ],
            normal: inputs.light_n.get(j),
            area: inputs.light_area[j],
            le: inputs.light_le.get(j),
        };
        let u_light = Vec2::new(u(dim::LIGHT_POSITION), u(dim::LIGHT_POSITION + 1));
        let sample = light.sample_li(p, u_light);
        let ls = sample.unwrap_or(SAMPLE_NONE);
        let same_side = ls.wi.dot(ng) * wo_world.dot(ng) > 0.0;
        let wi = frame.to_local(ls.wi);
        let f = bsdf.eval(wo, wi, TransportMode::Radiance) * wi.z.abs();
        let light_pdf = inputs.light_pmf[j] * ls.pdf;
        let w = power_heuristic(light_pdf, bsdf.pdf(wo, wi));
        out.has_light[j] = sample.is_some()
            & same_side
            & (ls.pdf > 0.0)
            & (ls.value.max_element() > 0.0)
            & (f.max_element() > 0.0);
        out.light_value
            .set(j, beta * f * ls.value * (w / light_pdf));
        out.segment_origin
            .set(j, offset_ray_origin_by_axis(p, ng, ls.p - p));
        out.segment_end
            .set(j, offset_ray_origin_by_axis(ls.p, ls.n, p - ls.p));

        // ---- BSDF sampling and roulette ------------------------------------------------------
        let u_direction = Vec2::new(u(dim::BSDF_DIRECTION), u(dim::BSDF_DIRECTION + 1));
        let sampled = bsdf.sample(wo, 0.0, u_direction, TransportMode::Radiance);
        let bs = sampled.unwrap_or(BSDF_NONE);
        let wi_world = frame.to_world(bs.wi);
        let beta = beta * bs.weight;
        let q = (beta * inputs.eta_squared[j]).max_element().min(1.0);
        // The negated comparisons are the scalar vertex's own tests, NaN included.
        let survives = !inputs.roulette[j] | !(u(dim::ROULETTE) >= q);
        out.continues[j] = sampled.is_some()
            & !(wi_world.dot(ng) * wo_world.dot(ng) <= 0.0)
            & (beta.max_element() > 0.0)
            & beta.is_finite()
            & survives;
        out.beta
            .set(j, if inputs.roulette[j] { beta / q } else { beta });
        out.pdf[j] = bs.pdf;
        out.origin
            .set(j, offset_ray_origin_by_axis(p, ng, wi_world));
        out.dir.set(j, wi_world);
    }
}

/// Stand-ins the lanes compute with where a sample does not exist (their results are masked).
const SAMPLE_NONE: crate::light::LightSample = crate::light::LightSample {
    p: Vec3::ZERO,
    n: Vec3::Z,
    wi: Vec3::Z,
    dist: 1.0,
    value: Vec3::ZERO,
    pdf: 0.0,
    delta: false,
};

const BSDF_NONE: crate::material::BsdfSample = crate::material::BsdfSample {
    wi: Vec3::Z,
    weight: Vec3::ZERO,
    pdf: 0.0,
    delta: false,
};
