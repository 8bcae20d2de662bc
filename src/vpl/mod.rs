//! Virtual point lights: the vertices of quasi-random light paths, and the film splats of the
//! light that reaches the camera through mirrors, glass and near-specular lobes.
//!
//! A light path starts on an emitter chosen by power, y₀ ~ p_A, with a cosine-distributed direction
//! ω₀ ~ p_ω (both from the sampler's light-path stream), and carries the weight
//!
//!   α₁ = L_e(y₀, ω₀) |cos θ₀| / (p_light · p_A(y₀) · p_ω(ω₀)),
//!   α_{k+1} = α_k · f_s(y_k, ω_in, ω_k) |cos θ_k| / (p_ω(ω_k) · q_k),
//!
//! q_k being the Russian-roulette survival probability, min(1, max component of f|cos|/p): the
//! quasi-random walk continues in proportion to the surface's reflectivity, so the VPLs carry
//! comparable flux. Every pass `k` uses light paths `[k·N, (k+1)·N)` of one low-discrepancy
//! sequence: more passes are more points of the same sequence, which is where consistency comes
//! from. With N paths, the VPL weights are divided by N — the number of *paths*, not of VPLs.
//!
//! VPLs are stored (a) on the emitter, weight 1/(N p_light p_A), whose "BSDF" toward a receiver
//! is the emitted radiance L_e (one-sided) or, for point and spot lights, the intensity I(ω) —
//! the point lights that approximate the area light, as in the accumulation buffer; and (b) at
//! every non-specular surface vertex, with the incoming direction ω_in needed to evaluate its
//! BSDF toward a receiver (glossy VPLs). Specular vertices store nothing: a VPL on a mirror would
//! need a delta connection. A VPL only lights the side of its surface that the light arrived on.
//!
//! Chain lobes. A connection evaluates the BSDF at both ends, so VPLs sit only on vertices with
//! a connectable lobe and radiate through those lobes only ([`crate::material::LobeSplit`]):
//! mirror, glass and near-specular Phong lobes are chain lobes, which light and camera paths
//! pass through by sampling. Light that reaches a camera-seen point through chain lobes
//! (L … S⁺ D E) is estimated twice, by light tracing with its own budget of paths
//! (`caustics`) and by the camera's gathering through the chain, weighted by MIS.

mod caustics;
mod generate;
mod walk;

pub use caustics::{trace_caustics, CausticMis, CausticSplats, CausticStrategy};
pub use generate::generate_vpls;
pub use walk::SAFETY_DEPTH;

use crate::geometry::{offset_ray_origin, Frame};
use crate::integrator::RayCounts;
use crate::material::lobes::PhongLobe;
use crate::material::LobeSplit;
use glam::Vec3;

impl Vpl {
    /// A VPL at `p` (geometric normal `ng`, shading normal `ns`) that lights the side of its
    /// surface `side` points to; for point and spot lights pass zero normals.
    pub fn new(p: Vec3, ng: Vec3, ns: Vec3, side: Vec3, flux: Vec3, kind: VplKind) -> Self {
        let target = if ng == Vec3::ZERO {
            p
        } else {
            offset_ray_origin(p, ng, side)
        };
        let frame = if ns == Vec3::ZERO {
            Frame::from_normal(Vec3::Z)
        } else {
            Frame::from_normal(ns)
        };
        Vpl {
            p,
            target,
            ng,
            frame,
            flux,
            kind,
            uniform: None,
        }
    }

    /// The same VPL, known to radiate `radiated` uniformly over its lit side.
    pub fn radiating_uniformly(self, radiated: Vec3) -> Self {
        Vpl {
            uniform: Some(self.flux * radiated),
            ..self
        }
    }
}

/// What a VPL radiates toward a receiver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VplKind {
    /// On light `light`: emits `Light::emitted_toward` (radiance, or intensity for delta lights).
    Emitter {
        /// Index into the scene's light set.
        light: u32,
        /// True for point and spot lights: no cosine at the VPL, and G is never bounded
        /// (a point light cannot be hit by a compensation ray, so its clamped-away energy could not
        /// be added back).
        delta: bool,
    },
    /// On a surface: reflects with the surface's BSDF the light that arrived from `wi`.
    Surface {
        /// The surface's BSDF at the VPL, textures resolved ([`crate::scene::Scene::bsdf_at`]).
        bsdf: crate::material::Bsdf,
        /// Unit direction toward the previous path vertex (world space).
        wi: Vec3,
    },
}

/// One virtual point light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vpl {
    /// Position.
    pub p: Vec3,
    /// End point of shadow rays toward it: `p` offset off its surface to the side it lights, so
    /// the gather loop computes no offsets per receiver–VPL pair.
    pub target: Vec3,
    /// Unit geometric normal (zero for point and spot lights).
    pub ng: Vec3,
    /// Shading frame (normal = local z; unused for point and spot lights).
    pub frame: Frame,
    /// Path weight α / N.
    pub flux: Vec3,
    /// What it radiates.
    pub kind: VplKind,
    /// flux × what it radiates, when that is the same toward every receiver on its lit side (a
    /// diffuse surface: α ρ/π; an area emitter: α L_e), so the gather skips the BSDF or light
    /// evaluation; `None` for glossy surfaces and point or spot lights.
    pub uniform: Option<Vec3>,
}

/// What the gather needs of a VPL that radiates uniformly over its lit side, in 60 bytes (the
/// [`Vpl`] it comes from holds a whole BSDF), computed once per pass ([`VplPass::uniform`])
/// instead of once per gather. `repr(C)`: the gather's AVX-512 rows load its first 14 floats
/// (p, n, ng, radiated, arrived) as one vector (`integrator::gather::avx512`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct UniformVpl {
    /// Position x.
    pub p: Vec3,
    /// Shading normal (the cosine at x).
    pub n: Vec3,
    /// Geometric normal.
    pub ng: Vec3,
    /// α times what it radiates.
    pub radiated: Vec3,
    /// For a surface VPL, (ω_in · n_g, ω_in · n): the side its light arrived on; (1, 1) for an
    /// area emitter.
    pub arrived: (f32, f32),
    /// A surface VPL (lights the side its light arrived on); false for an area emitter, which
    /// lights the side of its normal.
    pub surface: bool,
}

const _: () = assert!(std::mem::size_of::<Option<UniformVpl>>() == 60);
// The 14 floats in the order the AVX-512 rows read them, before `surface`.
const _: () = assert!(std::mem::offset_of!(UniformVpl, n) == 12);
const _: () = assert!(std::mem::offset_of!(UniformVpl, ng) == 24);
const _: () = assert!(std::mem::offset_of!(UniformVpl, radiated) == 36);
const _: () = assert!(std::mem::offset_of!(UniformVpl, arrived) == 48);
const _: () = assert!(std::mem::offset_of!(UniformVpl, surface) == 56);

impl UniformVpl {
    /// `vpl`'s, when it radiates uniformly.
    pub fn of(vpl: &Vpl) -> Option<Self> {
        let (arrived, surface) = match vpl.kind {
            VplKind::Surface { wi, .. } => ((wi.dot(vpl.ng), wi.dot(vpl.frame.n)), true),
            VplKind::Emitter { .. } => ((1.0, 1.0), false),
        };
        Some(UniformVpl {
            p: vpl.p,
            n: vpl.frame.n,
            ng: vpl.ng,
            radiated: vpl.uniform?,
            arrived,
            surface,
        })
    }
}

/// What the gather needs of a surface VPL on a connectable Phong lobe, whose rows it computes in
/// lanes (`integrator::gather::lobe_contributions`): toward a receiver y it radiates
/// α Φ ⊙ f_c(ω_o, ω_in), ω_o the direction from x to y. Computed once per pass
/// ([`VplPass::phong`]), as [`UniformVpl`] is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhongVpl {
    /// Position, normals and the side its light arrived on (`radiated` unused).
    pub at: UniformVpl,
    /// α Φ.
    pub flux: Vec3,
    /// Its connectable part.
    pub lobe: PhongLobe,
    /// Its frame's first tangent (the normal is `at.n`).
    pub s: Vec3,
    /// Its frame's second tangent.
    pub t: Vec3,
    /// ω_in in that frame.
    pub wi: Vec3,
}

impl PhongVpl {
    /// `vpl`'s, when it is a surface VPL on a connectable Phong lobe
    /// ([`LobeSplit::connectable_phong`]).
    pub fn of(vpl: &Vpl, split: &LobeSplit) -> Option<Self> {
        let VplKind::Surface { bsdf, wi } = vpl.kind else {
            return None;
        };
        let lobe = split.connectable_phong(&bsdf)?;
        let f = &vpl.frame;
        Some(PhongVpl {
            at: UniformVpl {
                p: vpl.p,
                n: f.n,
                ng: vpl.ng,
                radiated: Vec3::ZERO,
                arrived: (wi.dot(vpl.ng), wi.dot(f.n)),
                surface: true,
            },
            flux: vpl.flux,
            lobe,
            s: f.s,
            t: f.t,
            wi: f.to_local(wi),
        })
    }
}

/// The VPLs of one pass, grouped into interleaved subsets, plus the pass's caustic splats.
#[derive(Debug, Default)]
pub struct VplPass {
    /// VPLs, grouped by subset: subset `s` holds the VPLs of light paths `j` with `j mod S = s`.
    pub vpls: Vec<Vpl>,
    /// `UniformVpl::of` each of `vpls`, in the same order, `None` also for one that radiates
    /// nothing worth a shadow ray (a VPL without a view, or a pass built without them, is
    /// gathered by the general path: slower, the same estimate).
    pub uniform: Vec<Option<UniformVpl>>,
    /// `PhongVpl::of` each of `vpls`, in the same order; empty where none has one (or for a pass
    /// built without views).
    pub phong: Vec<Option<PhongVpl>>,
    /// `subset_start[s]..subset_start[s + 1]` indexes subset `s` in `vpls`.
    pub subset_start: Vec<usize>,
    /// Light paths traced (N).
    pub paths: u32,
    /// Radiance splatted onto the film by caustic light tracing, if the scene has chain lobes.
    pub caustics: Option<CausticSplats>,
    /// The camera the pass is rendered for (caustic MIS needs the pixel's density).
    pub camera: Option<crate::camera::Camera>,
    /// Rays traced while building the pass.
    pub rays: RayCounts,
}

impl VplPass {
    /// The VPLs of subset `s` of `S = subset_start.len() − 1`.
    pub fn subset(&self, s: usize) -> &[Vpl] {
        match (self.subset_start.get(s), self.subset_start.get(s + 1)) {
            (Some(&a), Some(&b)) => &self.vpls[a..b],
            _ => &[],
        }
    }

    /// The uniform views of subset `s`'s VPLs, in the order of [`VplPass::subset`]; empty when
    /// the pass has none.
    pub fn subset_uniform(&self, s: usize) -> &[Option<UniformVpl>] {
        self.subset_of(&self.uniform, s)
    }

    /// The Phong views of subset `s`'s VPLs, in the order of [`VplPass::subset`]; empty when
    /// the pass has none.
    pub fn subset_phong(&self, s: usize) -> &[Option<PhongVpl>] {
        self.subset_of(&self.phong, s)
    }

    /// Subset `s`'s part of `views`, one per VPL; empty where `views` does not cover it.
    fn subset_of<'a, T>(&self, views: &'a [T], s: usize) -> &'a [T] {
        match (self.subset_start.get(s), self.subset_start.get(s + 1)) {
            (Some(&a), Some(&b)) if b <= views.len() => &views[a..b],
            _ => &[],
        }
    }

    /// Number of subsets.
    pub fn subsets(&self) -> usize {
        self.subset_start.len().saturating_sub(1)
    }
}
