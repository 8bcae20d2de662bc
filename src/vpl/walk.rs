//! One quasi-random walk from the emitters, shared by the VPL paths and the caustic paths.
//!
//! The walk samples one lobe per vertex ([`LobeSplit::sample`]) and remembers, for the vertex it
//! arrives at, whether the light came through chain lobes (mirror, glass, near-specular Phong)
//! and where that chain began: the last vertex z that the light left through a connectable lobe
//! (or the emitter). The caustic MIS weight ([`super::caustics::CausticMis`]) needs z's density.

use crate::geometry::{Frame, Ray};
use crate::integrator::RayCounts;
use crate::light::EmissionSample;
use crate::material::{Bsdf, LobeSplit, TransportMode};
use crate::sampling::{dimensions as dim, SampleStream};
use crate::scene::{Scene, SurfaceHit};
use glam::Vec3;

/// Surface vertices after which a light path is cut even if roulette has not ended it (counted).
pub const SAFETY_DEPTH: u32 = 1024;

/// Where the chain of chain-lobe vertices in front of a vertex began.
#[derive(Clone, Copy, Debug)]
pub struct ChainOrigin {
    /// Light-side area density of z, the last vertex the light left through a connectable lobe,
    /// when z is an area emitter (light choice × 1/area); `None` when z is a point or spot light
    /// or a surface vertex (chains that light tracing alone takes).
    pub z_density: Option<f32>,
}

/// The emitter vertex of a light path.
pub struct EmitterVertex {
    /// Index of the light in the scene's light set.
    pub light: usize,
    /// Its selection probability.
    pub pmf: f32,
    /// The emission sample (point, normal, direction, densities).
    pub emission: EmissionSample,
}

/// A surface vertex of a light path.
pub struct LightVertex<'a> {
    /// The hit.
    pub hit: &'a SurfaceHit,
    /// The BSDF at the hit, textures resolved.
    pub bsdf: &'a Bsdf,
    /// Shading frame at the hit.
    pub frame: &'a Frame,
    /// Unit direction toward the previous vertex (where the light came from).
    pub toward_light: Vec3,
    /// Path weight α (flux before the division by the number of paths).
    pub beta: Vec3,
    /// `Some` when the light arrived through a chain lobe at the previous vertex.
    pub chain: Option<ChainOrigin>,
}

/// The first vertex of the light path of `stream`: a light chosen by power, a point on it and a
/// direction leaving it (the light-path dimensions of ARCHITECTURE.md); `None` when the sample
/// carries nothing (zero power or density).
pub fn sample_emitter_vertex(scene: &Scene, stream: &mut SampleStream) -> Option<EmitterVertex> {
    let lights = scene.lights();
    stream.seek(dim::LIGHT_PATH_CHOICE);
    let u_choice = stream.next_1d();
    stream.seek(dim::LIGHT_PATH_POSITION);
    let u_position = stream.next_2d();
    stream.seek(dim::LIGHT_PATH_DIRECTION);
    let u_direction = stream.next_2d();
    let (light, pmf, _) = lights.sample(u_choice)?;
    let emission = lights.lights()[light].sample_emission(u_position, u_direction)?;
    (pmf > 0.0 && emission.pdf_pos > 0.0).then_some(EmitterVertex {
        light,
        pmf,
        emission,
    })
}

/// Walks the light path of `stream` (dimensions of ARCHITECTURE.md's light-path table):
/// `vertex` sees every surface vertex it reaches. Its emitter vertex only starts it (the direct
/// light's emitter VPLs are a sequence of their own, [`super::generate_vpls`]).
pub fn walk_light_path(
    scene: &Scene,
    split: &LobeSplit,
    stream: &mut SampleStream,
    rays: &mut RayCounts,
    vertex: &mut dyn FnMut(&LightVertex),
) {
    let Some(EmitterVertex {
        light: li,
        pmf,
        emission,
    }) = sample_emitter_vertex(scene, stream)
    else {
        return;
    };
    let light = &scene.lights().lights()[li];
    // α₁ = L_e |cos| / (p_light p_A p_ω).
    let mut beta = emission.weight / pmf;
    if !(beta.max_element() > 0.0 && beta.is_finite()) {
        return;
    }
    let delta = light.is_delta();
    let mut ray = if delta {
        // A point light may lie exactly on a surface: t = 0 there is not a hit.
        Ray::leaving_point(emission.p, emission.dir)
    } else {
        Ray::spawn(emission.p, emission.n, emission.dir)
    };
    // z's density: the emitter's until the light leaves a vertex by a connectable lobe.
    let mut origin = (!delta).then_some(pmf * emission.pdf_pos);
    let mut chain: Option<ChainOrigin> = None;

    for depth in 0..SAFETY_DEPTH {
        rays.closest += 1;
        let Some(hit) = scene.intersect(&ray) else {
            return;
        };
        // Textures resolved once per vertex (Scene::bsdf_at), for the visitor too.
        let bsdf = &scene.bsdf_at(&hit);
        let toward_light = -ray.dir.normalize();
        let frame = Frame::from_normal(hit.ns);
        vertex(&LightVertex {
            hit: &hit,
            bsdf,
            frame: &frame,
            toward_light,
            beta,
            chain,
        });

        // ---- continue the walk ----------------------------------------------------------------
        stream.seek(dim::light_bounce(depth));
        let u_lobe = stream.next_1d();
        let u_dir = stream.next_2d();
        let u_roulette = stream.next_1d();
        let Some(ls) = split.sample(
            bsdf,
            frame.to_local(toward_light),
            u_lobe,
            u_dir,
            TransportMode::Importance,
        ) else {
            return;
        };
        let next = frame.to_world(ls.wi);
        // Reflection stays on the side of the true surface the light arrived on.
        if !bsdf.has_delta() && next.dot(hit.ng) * toward_light.dot(hit.ng) <= 0.0 {
            return;
        }
        // Roulette on the surface's reflectivity (the quasi-random walk).
        let q = ls.weight.max_element().min(1.0);
        if !(q > 0.0) || u_roulette >= q {
            return;
        }
        beta *= ls.weight / q;
        if !beta.is_finite() {
            return;
        }
        chain = if ls.chain {
            Some(ChainOrigin { z_density: origin })
        } else {
            origin = None;
            None
        };
        ray = Ray::spawn(hit.p, hit.ng, next);
    }
    rays.capped_paths += 1;
}
