//! Instant radiosity, ray traced, with the weak singularity bounded and compensated.
//!
//! At the first non-specular camera vertex y, seen from z (camera paths first follow mirror and
//! glass chains, adding L_e wherever they meet an emitter):
//!
//!   L(y→z) = L_e(y→z) + Σ_j L_j(x_j→y) f_r(x_j, y, z) V(x_j, y) min{G(x_j, y), b}      (VPL sum)
//!          + ∫ L(h(y,ω)→y) f_r(ω, y, z) · max{G(h, y) − b, 0} / G(h, y) · |cos θ_y| dω   (residual)
//!
//! with G(x, y) = |cos θ_x| |cos θ_y| / ‖x − y‖² (shading normals; min{G,b} + max{G−b,0} = G
//! for every G, so the two parts add up to the unbounded term; `geometric_term` computes G for
//! the residual weight and general VPLs, `gather::uniform_contribution` the same G without a
//! square root for the common uniform VPL, equal up to rounding). The residual
//! integral (Kollig & Keller, "Illumination in the Presence of Weak Singularities") is estimated by
//! `residual_rays`: one direction ω ~ f_r |cos| / p from y, and L at the hit h by the *same*
//! estimator recursively (L_e(h→y) + VPL sum at h + its own residual), ended by Russian roulette,
//! never by a depth cap. Since G ≤ |cos θ_y| / d², only hits closer than √(|cos θ_y| / b) can have
//! G > b, so the residual ray is traced only that far; a miss or a hit with G ≤ b adds exactly 0.
//! The total is unbiased for the unbounded solution; only bounding (`ir-clamped`) is the talk's
//! "biased result of only bounding", darker in corners; `ir-unbounded` is the raw VPL estimator.
//!
//! Decisions:
//! - **Direct light is in the VPL sum**: emitter VPLs are the point lights approximating the area
//!   lights, as in the accumulation buffer, so the clamp bounds them too, and the residual
//!   recursion adds L_e(h→y) at emitter hits: emission is counted exactly once either way (no
//!   separate next-event estimation).
//! - **The emitter VPLs are a set of their own**: N_e per pass from the direct-light sequence
//!   (default two per camera sample, N_e = 2S), not the light paths' first vertices, so the
//!   points on the lights are counted apart from the paths. Measured on the Cornell box at 256²
//!   (`scripts/ir-efficiency`, docs/performance.md "Third round"): at 32 paths per pass the
//!   shadow rays fall from 33.1 M to 24.1 M per 8 passes while the non-emitter RMSE at equal
//!   passes moves from 0.00478 to 0.00483; at 48 paths, 4, 8 and 16 emitter VPLs per pass give
//!   0.00411, 0.00392 and 0.00388: the direct light is a small part of the noise. (Both before
//!   the light paths' emission direction moved to dimensions 0, 1.)
//! - **48 light paths and 2 emitter VPLs per camera sample** (N = 384, N_e = 16, S = 8; 24 and 1
//!   before), 24 paths in scenes with glossy lobes: a gather's uniform rows are cheap (8 lanes
//!   at once, 16 in AVX-512), its camera paths are not, so more VPLs per camera sample pay.
//!   Measured on the Cornell box 256² with
//!   `scripts/ir-efficiency --seeds 24`, the MSE of a setting to 1.4–3 % (the VPL sets' smooth
//!   error varies much from seed to seed: two seeds had hidden this; docs/performance.md,
//!   "Seventeenth round"). MSE × s (median / fastest seconds) against 24 paths and 1 emitter VPL:
//!   32 and 2 give 0.81 / 0.84, 48 and 2 give 0.74 / 0.73, 64 and 2 give 0.72 / 0.80 (with the
//!   AVX2 rows, as a CPU without AVX-512 runs them, 48 and 2 gave 0.88 / 0.88); with
//!   S = 8, 384 and 16 against 192 and 8 give 0.78 / 0.85. Where the error is not the VPL set's
//!   (cornell-specular, 92 % of whose squared error is in 1 % of its pixels: caustics of the
//!   camera paths) the MSE stays and the pass costs up to a tenth more (48 and 2: 0.97 / 1.11).
//!   With glossy lobes the MSE stays as well (cornell-glossy 128², 91 % of it in 1 % of the
//!   pixels) and the pass costs more: 48 and 2 gave 1.26 / 1.28 when glossy VPLs and receivers
//!   were computed one at a time, and still 0.95 / 0.92 of the old build's 24 and 2 once their
//!   rows became lanes, against 0.78 / 0.79 for 24 and 2 (docs/performance.md, "Eighteenth
//!   round"), so such scenes keep 24 paths per sample.
//!   The second emitter VPL is for short renders: at 48 paths, 2 against 1 give 0.85 of the
//!   MSE at 8 passes and 0.975 at 32 (the passes' Sobol' points on the lights stratify the
//!   direct light); 3 give 1.03 at 32 (weaker emitter VPLs fall below the culling threshold).
//! - **The weak VPLs culled** (t = 0.2):
//!   every VPL's unoccluded term is cheap (8 lanes at once), its shadow rays are not, so the
//!   gather evaluates four times the VPLs of the earlier default (6 per sample, no culling) and
//!   traces a weak one in proportion to what it gives the octet (`ContributionTable::cull`).
//!   More VPLs per pass only paid once the bound was raised with them (below); 96 paths with
//!   (5/D)² had been the default before (docs/performance.md, "Fifth round" and "Sixth round").
//! - **Culling as a control variate, at t = 0.2** (`ContributionTable::sums`): the weak rows'
//!   roulette estimates Σ c (V − α) around α W, α the receiver's strong rows' visible share, so
//!   the weak VPLs a receiver sees cost little noise, and the weak rows decide by systematic
//!   sampling. That made a threshold four times the earlier 0.05 pay: 61 % fewer shadow rays on
//!   the Cornell box for 9 % more variance at equal passes, where the plain roulette at 0.2
//!   had 44 % more (docs/performance.md, "Ninth round", with the other scenes).
//! - **The automatic bound** b = (10 / D)², D the scene's bounding-box diagonal: residual rays
//!   are at most D/10 long. G scales as 1/length², so b scales with the scene, and a scaled scene
//!   renders the same image (tested). A larger b moves part of the estimate from path-traced
//!   residual rays (the fireflies of the mirror scenes, the sparse bright pixels along the
//!   Cornell box's edges) to the VPL sum, whose splotches more VPLs per pass keep down. Measured
//!   together with N (docs/performance.md, "Sixth round": seed variance at equal passes times
//!   callgrind instructions, relative to 96 paths and (5/D)²): 192 paths and (10/D)² give 0.80
//!   on the Cornell box, 0.70 with the light next to a wall, 0.83–0.84 on the two mirror scenes,
//!   1.04–1.09 on the two glass scenes, where the VPL set does not hold the error, and 1.05 on
//!   cornell-glossy, whose glossy VPLs were then computed a lane at a time. (10/D)² with
//!   96 paths loses on the diffuse scenes (1.09–1.17); 384 paths (and 32 emitter VPLs) win more
//!   on them (0.52–0.79) and lose 1.41 on caustics-glass; more emitter VPLs or another culling
//!   threshold (0.03, 0.08) did not pay (with the plain roulette of then; see the culling item
//!   above). (At 48 paths, b = (5/D)² had the least equal-time error on the Cornell box,
//!   3.4e-3 against 3.9e-3 for (10/D)².)
//! - **Left out where the scene does not need it**: no residual ray from a receiver that nothing
//!   lies within reach of (`ResidualReach`: a precomputed bit per texel of each flat triangle;
//!   bitwise the same image), no residual rays when b = ∞, no caustic
//!   splatting without specular materials, no shadow ray for a VPL whose contribution is exactly
//!   zero (back-facing, behind the light, outside a spot cone).
//!
//! # Parameters
//! | name        | meaning                                              | default          |
//! |-------------|------------------------------------------------------|------------------|
//! | `bound`     | b, in 1/length² of the scene's units                 | (10/D)²          |
//! | `vpl_paths` | light paths per pass (N)                             | 48S (glossy: 24S) |
//! | `direct_vpls` | emitter VPLs per pass (N_e), the direct light      | 2S               |
//! | `subsets`   | camera samples per pixel per pass = VPL subsets (S)  | 8                |
//! | `shadow_cull` | culling threshold T relative to each receiver's VPL sum, decided per VPL of the octet (`ContributionTable::cull`) | 0.2 |
//!
//! A render bounded by time alone takes passes of S = 1 (so N = 48 or 24, N_e = 2) (`crate::render::ir_settings`).

use super::gather::{
    bounded_value, delta_geometry, lobe_contributions, row_luminance, set_bits,
    uniform_contribution, uniform_row, uniform_row_pairs, Avx2, Avx512, ContributionTable,
    DeltaVpl, LobeSource, PhongLanes, ReceiverLanes, ReceiverPoint, LIVE,
};
use super::residual_reach::ResidualReach;
use super::{contributes, IrSettings, RayCounts};
use crate::camera::Camera;
use crate::embree::{Coherence, Packet16, SegmentPackets};
use crate::error::{Error, Result};
use crate::geometry::{offset_ray_origin, Frame, Ray};
use crate::material::lobes::DEFAULT_NEAR_SPECULAR_EXPONENT;
use crate::material::{LobeSplit, TransportMode};
use crate::sampling::{dimensions as dim, SampleStream, Sampler};
use crate::scene::{Scene, SurfaceHit};
use crate::simd;
use crate::vpl::{
    generate_vpls, trace_caustics, CausticMis, CausticStrategy, UniformVpl, Vpl, VplKind, VplPass,
};
use glam::Vec3;

/// Vertices after which a camera path is cut even if roulette has not ended it (counted).
pub const SAFETY_DEPTH: u32 = 1024;
/// Default caustic light paths per pass, per pixel of the film (M = this × width × height).
pub const DEFAULT_CAUSTIC_PATHS_PER_PIXEL: f32 = 1.0;
/// Default light paths per camera sample of a pass, N = this × S, in a scene without glossy
/// lobes (see the module doc's decisions).
pub const VPL_PATHS_PER_SAMPLE: u32 = 48;
/// The same in a scene with glossy lobes, whose error more VPLs do not lower (its fireflies).
pub const VPL_PATHS_PER_SAMPLE_GLOSSY: u32 = 24;

/// Default light paths per camera sample for a scene with these features.
pub fn vpl_paths_per_sample(features: &crate::scene::Features) -> u32 {
    if features.glossy {
        VPL_PATHS_PER_SAMPLE_GLOSSY
    } else {
        VPL_PATHS_PER_SAMPLE
    }
}
/// Default camera samples per pixel per pass (= VPL subsets).
pub const DEFAULT_SUBSETS: u32 = 8;
/// Default emitter VPLs per camera sample of a pass: N_e = this × S (see the module doc's
/// decisions).
pub const DIRECT_VPLS_PER_SAMPLE: u32 = 2;
/// Default shadow-ray culling threshold, relative to each receiver's unoccluded VPL sum.
pub const DEFAULT_SHADOW_CULL: f32 = 0.2;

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

/// The automatic bound for a scene of bounding-box diagonal `diagonal`: b = (10 / D)², so
/// residual rays are at most D/10 long (see the module doc's decisions for the measurements).
pub fn automatic_bound(diagonal: f32) -> f32 {
    let d = diagonal.max(f32::MIN_POSITIVE);
    (10.0 / d) * (10.0 / d)
}

/// Instant radiosity (see the module documentation).
#[derive(Clone, Debug)]
pub struct InstantRadiosity {
    bounding: Bounding,
    bound: f32,
    automatic: bool,
    paths: u32,
    subsets: u32,
    /// Emitter VPLs per pass (N_e).
    direct: u32,
    split: LobeSplit,
    /// Some material of the scene has a chain lobe: gathering and caustics are needed.
    chains: bool,
    /// Caustic light paths per pixel of the film (M = this × width × height).
    caustic_density: f32,
    /// The caustic strategies and their weights (M is 0 when no caustic paths are traced).
    caustics: CausticMis,
    /// Shadow-ray culling threshold t, relative to each receiver's unoccluded VPL sum (0: off).
    shadow_cull: f32,
    /// Where residual rays cannot hit anything (no grid where one would not pay, or where
    /// residual rays gather chains and so are not bounded by the range).
    reach: Option<ResidualReach>,
}

/// How the current camera-path vertex was reached: what its contributions are weighted by.
#[derive(Clone, Copy, Debug)]
enum Link {
    /// The camera ray: the vertex is seen directly.
    Camera,
    /// Through a chain lobe, or from the camera's own chain: everything counts once.
    Through,
    /// By a connectable-lobe direction from `from` (the residual / gathering ray).
    Connectable {
        /// The vertex the direction left.
        from: Vec3,
        /// |cos θ| of the direction at `from` (shading normal).
        cos_from: f32,
        /// `Some(S p_C)` when `from` is seen directly by the camera and MIS is on: the
        /// camera-side density of the direction, for the caustic weight.
        seen: Option<f64>,
        /// `from` is seen directly by the camera.
        camera_seen: bool,
    },
    /// Through chain lobes from a camera-seen vertex, caustic MIS pending: the weight is fixed
    /// at the first vertex whose light is taken (the chain origin z of [`crate::vpl::CausticMis`]).
    Pending {
        /// S p_C of the chain's first direction.
        camera_density: f64,
    },
}

/// What the contributions of one vertex are multiplied by.
#[derive(Clone, Copy, Debug)]
struct Weights {
    /// Emitted radiance.
    emit: f32,
    /// The VPL sum and what follows a connectable lobe.
    connect: f32,
    /// What follows a chain lobe (`None`: pending, fixed one vertex later).
    chain: Option<f32>,
}

/// Camera paths traced together by [`InstantRadiosity::radiance_octet`] (one 8-wide packet's
/// width for its later vertices; the render loop traces two octets' camera rays as one packet
/// of 16).
pub const LANES: usize = 8;

/// One camera path between the stages of the wavefront.
#[derive(Clone, Copy, Debug)]
struct CameraPath {
    /// Radiance gathered so far.
    total: Vec3,
    /// Path throughput up to the current vertex.
    beta: Vec3,
    /// How the vertex the ray will hit is reached.
    link: Link,
    /// The step that reached that vertex: its weight, the part of it roulette follows, and the
    /// depth of the vertex that sampled it (whose block holds its roulette number).
    step: (Vec3, f32, u32),
    /// The ray to the next vertex.
    ray: Ray,
    /// Still being traced.
    live: bool,
    /// Residual (connectable-lobe) rays traced.
    residual: u64,
    /// Residual rays not traced: nothing within their range ([`ResidualReach`]).
    residual_skipped: u64,
}

impl CameraPath {
    /// A path starting with camera ray `ray` (`None`: an unused lane).
    fn new(ray: Option<&Ray>) -> Self {
        CameraPath {
            total: Vec3::ZERO,
            beta: Vec3::ONE,
            link: Link::Camera,
            step: (Vec3::ONE, 1.0, 0),
            ray: ray.copied().unwrap_or(Ray::new(Vec3::ZERO, Vec3::Z)),
            live: ray.is_some(),
            residual: 0,
            residual_skipped: 0,
        }
    }
}

/// A camera-path vertex between its arrival and its leaving.
#[derive(Clone, Copy, Debug)]
struct Vertex {
    hit: SurfaceHit,
    /// The BSDF at the hit, textures resolved.
    bsdf: crate::material::Bsdf,
    /// Unit direction toward the previous vertex.
    wo: Vec3,
    weights: Weights,
    /// Its VPL sum is needed (a connectable lobe with a positive weight).
    gathers: bool,
}

/// A gather's buffers, kept for the octet's whole path: its contribution table and the
/// packets of its shadow rays.
type GatherScratch = (ContributionTable, SegmentPackets);

thread_local! {
    /// Each render thread's gather buffers (they grow to the largest gather and stay).
    static GATHER_SCRATCH: std::cell::RefCell<GatherScratch> = Default::default();
}

/// What a VPL contribution needs of its receiver, computed once per vertex.
#[derive(Clone, Copy, Debug)]
struct Receiver {
    p: Vec3,
    ng: Vec3,
    ns: Vec3,
    bsdf: crate::material::Bsdf,
    frame: Frame,
    wo_local: Vec3,
    /// wo · n_g: the side the receiver is seen from.
    side: f32,
    /// The connectable part f_c where it is one constant on the side seen (ρ/π of a Lambertian
    /// receiver, k_d/π of a Phong one whose glossy lobe is a chain lobe): such a receiver needs
    /// no frame change, and its contributions from uniform VPLs are the lanes'.
    diffuse: Option<Vec3>,
    /// Else the connectable Phong lobe, where the gather computes it in lanes
    /// ([`LobeSplit::connectable_phong`]).
    phong: Option<crate::material::lobes::PhongLobe>,
    /// The shadow rays' origin: every VPL that passes the side test lies on wo's side of y.
    origin: Vec3,
}

impl Receiver {
    #[inline]
    fn new(v: &Vertex, split: &LobeSplit) -> Self {
        let y = &v.hit;
        let frame = Frame::from_normal(y.ns);
        Receiver {
            p: y.p,
            ng: y.ng,
            ns: y.ns,
            bsdf: v.bsdf,
            frame,
            wo_local: frame.to_local(v.wo),
            side: v.wo.dot(y.ng),
            // (A Phong floor with a sharp lobe took the general path for every VPL: 2/3 of the
            // contributions computed one at a time on scenes/cornell-glossy.)
            diffuse: split.uniform_connectable(&v.bsdf),
            phong: split.connectable_phong(&v.bsdf),
            origin: offset_ray_origin(y.p, y.ng, v.wo),
        }
    }

    /// The receiver as a uniform VPL's contribution sees it.
    #[inline]
    fn point(&self) -> ReceiverPoint {
        ReceiverPoint {
            p: self.p.to_array(),
            ng: self.ng.to_array(),
            ns: self.ns.to_array(),
            side: self.side,
            wo_z: self.wo_local.z,
        }
    }

    /// Puts this receiver in lane `l` of a gather where its contributions from uniform VPLs
    /// are the lanes' (a diffuse one whose ρ/π contributes, or one with a connectable Phong
    /// lobe, whose lobe goes to `phong`); else leaves the lane inactive, to be computed one at a
    /// time.
    #[inline]
    fn set_lane(&self, l: usize, lanes: &mut ReceiverLanes, phong: &mut Option<PhongLanes>) {
        let (wo_z, side) = (self.wo_local.z, self.side);
        if let Some(albedo) = self.diffuse.filter(|&f| contributes(f)) {
            lanes.set(l, self.p, self.ng, self.ns, side, wo_z, albedo);
        } else if let Some(lobe) = self.phong {
            lanes.set(l, self.p, self.ng, self.ns, side, wo_z, lobe.kd_pi);
            let f = &self.frame;
            phong
                .get_or_insert_with(PhongLanes::default)
                .set(l, &lobe, self.wo_local, f.s, f.t);
        }
    }
}

impl InstantRadiosity {
    /// The estimator for `scene` rendered at `resolution`; `ir.bound` None = automatic, ignored
    /// for [`Bounding::Unbounded`].
    ///
    /// # Errors
    /// A bound that is not positive, zero light paths or subsets, more subsets than paths, a
    /// negative caustic density or near-specular exponent.
    pub fn new(
        bounding: Bounding,
        ir: &IrSettings,
        scene: &Scene,
        resolution: (u32, u32),
    ) -> Result<Self> {
        let subsets = ir.samples_per_pass.unwrap_or(
            ir.vpl_paths
                .map_or(DEFAULT_SUBSETS, |n| DEFAULT_SUBSETS.min(n.max(1))),
        );
        let paths = ir
            .vpl_paths
            .unwrap_or(vpl_paths_per_sample(&scene.features()).saturating_mul(subsets));
        if paths == 0 {
            return Err(Error::Settings("--vpl-paths must be at least 1".into()));
        }
        if subsets == 0 || subsets > paths {
            return Err(Error::Settings(format!(
                "--samples-per-pass {subsets}: expected 1 to --vpl-paths ({paths}), one VPL subset per camera sample"
            )));
        }
        let direct = ir
            .direct_vpls
            .unwrap_or(DIRECT_VPLS_PER_SAMPLE.saturating_mul(subsets));
        if direct == 0 {
            return Err(Error::Settings(
                "--direct-vpls must be at least 1: the emitter VPLs are the direct light".into(),
            ));
        }
        if let Some(b) = ir.bound {
            if !(b > 0.0) || b.is_nan() {
                return Err(Error::Settings(format!(
                    "--bound {b}: expected a positive number (or inf)"
                )));
            }
        }
        let caustic_density = ir
            .caustic_paths_per_pixel
            .unwrap_or(DEFAULT_CAUSTIC_PATHS_PER_PIXEL);
        if !(caustic_density >= 0.0 && caustic_density.is_finite()) {
            return Err(Error::Settings(format!(
                "--caustic-paths {caustic_density}: expected a finite number ≥ 0 of light paths per pixel"
            )));
        }
        let near_specular = ir.near_specular.unwrap_or(DEFAULT_NEAR_SPECULAR_EXPONENT);
        if !(near_specular >= 0.0) {
            return Err(Error::Settings(format!(
                "--near-specular {near_specular}: expected a Phong exponent ≥ 0 (or inf)"
            )));
        }
        let shadow_cull = ir.shadow_cull.unwrap_or(DEFAULT_SHADOW_CULL);
        if !(0.0..=1.0).contains(&shadow_cull) {
            return Err(Error::Settings(format!(
                "--shadow-cull {shadow_cull}: expected a fraction of the VPL sum from 0 (off) to 1"
            )));
        }
        let (bound, automatic) = match (bounding, ir.bound) {
            (Bounding::Unbounded, _) => (f32::INFINITY, false),
            (_, Some(b)) => (b, false),
            (_, None) => (automatic_bound(scene.bounds_diagonal()), true),
        };
        let split = LobeSplit { near_specular };
        let chains = scene.materials().iter().any(|m| split.has_chain(&m.bsdf));
        // Without chain lobes every residual ray is bounded by its range (`leave`).
        let reach = (bounding == Bounding::Compensated && bound.is_finite() && !chains)
            .then(|| {
                let mesh = scene.mesh();
                ResidualReach::new(
                    &mesh.positions,
                    mesh.normals.as_deref(),
                    &mesh.triangles,
                    (1.0 / bound).sqrt(),
                )
            })
            .flatten();
        let mut strategy = ir.caustics.unwrap_or(CausticStrategy::Mis);
        let (w, h) = resolution;
        let mut light_paths = (caustic_density as f64 * w as f64 * h as f64).ceil() as u64;
        if !chains || strategy == CausticStrategy::Gathering {
            light_paths = 0;
        }
        if light_paths == 0 && chains {
            strategy = CausticStrategy::Gathering;
        }
        Ok(InstantRadiosity {
            bounding,
            bound,
            automatic,
            paths,
            subsets,
            direct,
            split,
            chains,
            caustic_density,
            caustics: CausticMis {
                strategy,
                camera_samples: subsets,
                light_paths: light_paths.min(u32::MAX as u64) as u32,
            },
            shadow_cull,
            reach,
        })
    }

    /// Camera samples per pixel per pass.
    pub fn samples_per_pass(&self) -> u32 {
        self.subsets
    }

    /// Light paths (N) and emitter VPLs (N_e) per pass.
    pub fn vpl_set_size(&self) -> (u32, u32) {
        (self.paths, self.direct)
    }

    /// The bound b in use (∞ when unbounded).
    pub fn bound(&self) -> f32 {
        self.bound
    }

    /// Caustic light paths per pass (M; 0 when none are traced).
    pub fn caustic_paths(&self) -> u32 {
        self.caustics.light_paths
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
                    " (auto: (10/diagonal)^2)"
                } else {
                    ""
                }
            )
        } else {
            "b = inf".to_string()
        };
        let chains = if !self.chains {
            "no mirror, glass or near-specular lobes".to_string()
        } else {
            let lobes = format!(
                "chain lobes (mirror, glass, Phong exponent >= {}) sampled",
                self.split.near_specular
            );
            match self.caustics.strategy {
                CausticStrategy::Gathering => format!("{lobes}, caustics by camera gathering only"),
                s => format!(
                    "{lobes}, caustic light tracing {} paths/pass ({} per pixel){}",
                    self.caustics.light_paths,
                    self.caustic_density,
                    if s == CausticStrategy::Mis {
                        ", MIS with camera gathering"
                    } else {
                        " only"
                    }
                ),
            }
        };
        let cull = if self.shadow_cull > 0.0 {
            format!(
                ", shadow rays of VPLs below {} x each receiver's VPL sum culled by roulette",
                self.shadow_cull
            )
        } else {
            String::new()
        };
        format!(
            "instant radiosity: {} emitter VPLs + {} light paths/pass from {} lights, {}, {}{}, {}, {}",
            self.direct,
            self.paths,
            scene.lights().lights().len(),
            match self.subsets {
                1 => "1 sample/pixel/pass".to_string(),
                s => format!("{s} samples/pixel/pass in interleaved VPL subsets"),
            },
            bound,
            cull,
            match (self.bounding, self.compensates()) {
                (Bounding::Compensated, true) => match &self.reach {
                    Some(reach) => {
                        let (set, all) = reach.missing_texels();
                        format!(
                            "bounded + residual rays (unbiased; none where nothing lies within \
                             range: {:.0} % of {all} texels)",
                            100.0 * set as f64 / all.max(1) as f64
                        )
                    }
                    None => "bounded + residual rays (unbiased)".to_string(),
                },
                (Bounding::Clamped, _) => "bounded only (biased)".to_string(),
                _ => "unbounded".to_string(),
            },
            chains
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
        let mut data = generate_vpls(
            scene,
            &self.split,
            sampler,
            pass,
            self.paths,
            self.subsets,
            self.direct,
        );
        data.camera = Some(*camera);
        if self.caustics.light_paths > 0 {
            let (splats, rays) =
                trace_caustics(scene, &self.split, sampler, camera, &self.caustics, pass);
            data.caustics = Some(splats);
            data.rays.add(&rays);
        }
        data
    }

    /// Radiance along camera ray `ray` for camera sample `subset` of the pass: the octet
    /// estimator with one lane ([`InstantRadiosity::radiance_octet`]).
    pub fn radiance(
        &self,
        scene: &Scene,
        pass: &VplPass,
        subset: usize,
        ray: Ray,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> Vec3 {
        let mut out = [Vec3::ZERO];
        self.radiance_octet(
            scene,
            pass,
            subset,
            (&[ray], None),
            std::slice::from_mut(stream),
            counts,
            &mut out,
            &mut [0],
        );
        out[0]
    }

    /// Radiance along up to 8 camera rays of the same camera sample `subset` (so the same VPL
    /// subset), by the same estimator at every vertex of each camera path (iteratively):
    ///
    ///   L(v→u) ≈ w_e L_e(v→u) + w_c Σ_j VPL_j(v→u)                       (connectable lobes)
    ///          + [one lobe sampled at v] f|cos|/p · (w_c or w_n) · L(next→v)
    ///
    /// where the weights of v come from how v was reached (`Link`): 1 along the camera's own
    /// chain and after a chain lobe; after a connectable-lobe direction from u, the residual
    /// fraction max{G−b,0}/G for what the VPL sum at u already holds (v's emission and
    /// connectable lobes) and, for v's chain lobes, 1 (gathering) — or, where u is seen by the
    /// camera, the caustic MIS weight against light tracing. Russian roulette on each step's
    /// weight ends the path.
    ///
    /// The paths advance together, a vertex at a time (a wavefront of up to 8 lanes): their VPL
    /// sums are one gather, whose shadow rays go VPL by VPL from all the lanes' receivers
    /// (`InstantRadiosity::vpl_sums`). Each lane's value is bitwise what it is alone, given its
    /// camera ray's hit: its sample values, operations and summation order do not depend on
    /// the other lanes (the hit itself may, at an exact tie between overlapping triangles,
    /// depend on the packet it was traced in: see `embree::Coherence`).
    /// `out[i]` is lane i's radiance; `residual[i]` is increased by its residual rays. The camera
    /// rays' closest hits are `camera_hits[i]` for `rays[i]` where the caller traced them (the
    /// render loop traces two neighbouring octets' camera rays as one coherent packet of 16),
    /// else one coherent packet of 16 here.
    #[allow(clippy::too_many_arguments)]
    pub fn radiance_octet(
        &self,
        scene: &Scene,
        pass: &VplPass,
        subset: usize,
        (rays, camera_hits): (&[Ray], Option<&[Option<SurfaceHit>]>),
        streams: &mut [SampleStream],
        counts: &mut RayCounts,
        out: &mut [Vec3],
        residual: &mut [u64],
    ) {
        // The whole wavefront is compiled for AVX2 where the CPU has it: the gather's
        // lane-parallel arithmetic (`super::gather`) is then 8 wide.
        // The gather's buffers are kept per thread: no allocation per octet.
        GATHER_SCRATCH.with_borrow_mut(|scratch| {
            simd::with_avx2_fma(
                #[inline(always)]
                || {
                    let n = rays
                        .len()
                        .min(LANES)
                        .min(streams.len())
                        .min(out.len())
                        .min(residual.len())
                        .min(camera_hits.map_or(LANES, |h| h.len()));
                    let mut paths: [CameraPath; LANES] =
                        std::array::from_fn(|i| CameraPath::new(rays.get(i)));
                    let mut vertices: [Option<Vertex>; LANES] = [None; LANES];
                    let mut live = n;
                    for depth in 0..SAFETY_DEPTH {
                        if live == 0 {
                            break;
                        }
                        // The camera rays of neighbouring pixels are coherent: one packet, as
                        // the render loop traces them.
                        let mut hits = [None; LANES];
                        if depth == 0 {
                            match camera_hits {
                                Some(given) => {
                                    debug_assert_eq!(given.len(), rays.len(), "a hit per ray");
                                    hits[..n].copy_from_slice(&given[..n]);
                                }
                                None => {
                                    let rays: [Ray; LANES] = std::array::from_fn(|i| paths[i].ray);
                                    scene.intersect16(
                                        &mut Packet16::new(),
                                        &rays[..n],
                                        &mut hits[..n],
                                        Coherence::Coherent,
                                    );
                                }
                            }
                        }
                        for (((path, vertex), hit), stream) in paths[..n]
                            .iter_mut()
                            .zip(vertices.iter_mut())
                            .zip(hits)
                            .zip(streams.iter_mut())
                        {
                            *vertex = if path.live {
                                counts.closest += 1;
                                let hit = if depth == 0 {
                                    hit
                                } else {
                                    scene.intersect(&path.ray)
                                };
                                self.arrive(scene, path, hit, stream)
                            } else {
                                None
                            };
                        }
                        // The octet's culling number: the first gathering lane's (the
                        // decisions are per VPL for all lanes, `ContributionTable::cull`).
                        let mut cull_number = 0.0f32;
                        if self.shadow_cull > 0.0 {
                            if let Some((_, stream)) = vertices[..n]
                                .iter()
                                .zip(streams.iter_mut())
                                .find(|(v, _)| v.as_ref().is_some_and(|v| v.gathers))
                            {
                                stream.seek(dim::bounce(depth) + dim::SHADOW_CULL);
                                cull_number = stream.next_1d();
                            }
                        }
                        let sums = self.vpl_sums(
                            scene,
                            pass,
                            subset,
                            &vertices[..n],
                            cull_number,
                            scratch,
                            counts,
                        );
                        live = 0;
                        for ((path, vertex), (stream, sum)) in paths[..n]
                            .iter_mut()
                            .zip(&vertices)
                            .zip(streams.iter_mut().zip(sums))
                        {
                            let Some(vertex) = vertex else {
                                path.live = false;
                                continue;
                            };
                            if vertex.gathers {
                                path.total += path.beta * vertex.weights.connect * sum;
                            }
                            path.live = self.leave(pass, path, vertex, stream, depth);
                            live += path.live as usize;
                        }
                    }
                    for ((path, o), r) in paths[..n]
                        .iter()
                        .zip(out.iter_mut())
                        .zip(residual.iter_mut())
                    {
                        if path.live {
                            counts.capped_paths += 1;
                        }
                        counts.residual += path.residual;
                        counts.residual_skipped += path.residual_skipped;
                        *r += path.residual;
                        *o = path.total;
                    }
                },
            )
        })
    }

    /// The first half of a camera-path vertex: roulette on the step that reached it, its
    /// emission; `None` when the path ends here (a miss, or roulette).
    #[inline]
    fn arrive(
        &self,
        scene: &Scene,
        path: &mut CameraPath,
        hit: Option<SurfaceHit>,
        stream: &mut SampleStream,
    ) -> Option<Vertex> {
        let v = hit?;
        let material = scene.material(v.material);
        let bsdf = scene.bsdf_at(&v);
        let wo = -path.ray.dir.normalize();
        let emits = material.is_emissive() && wo.dot(v.ng) > 0.0;
        let connectable = self.split.has_connectable(&bsdf);
        let chain = self.split.has_chain(&bsdf);
        let w = self.weights(scene, &path.link, &v, wo);
        // ---- roulette on the step that led here, knowing what it can still add ----------------
        // The residual fraction takes part (a residual ray with max{G−b,0}/G ≈ 0 is not worth
        // following); an MIS weight does not: rouletting on it would turn the weighted sum of two
        // strategies back into choosing one, with its variance.
        if !matches!(path.link, Link::Camera) {
            let reach = if matches!(path.link, Link::Pending { .. }) {
                1.0
            } else {
                [
                    if emits { w.emit } else { 0.0 },
                    if connectable { w.connect } else { 0.0 },
                    if chain { w.chain.unwrap_or(1.0) } else { 0.0 },
                ]
                .into_iter()
                .fold(0.0f32, f32::max)
            };
            let (weight, follows, from) = path.step;
            let q = (follows * reach).min(1.0);
            if !(q > 0.0) {
                return None;
            }
            // The roulette number is drawn only when it can end the path (q < 1).
            if q < 1.0 {
                stream.seek(dim::bounce(from) + dim::ROULETTE);
                if stream.next_1d() >= q {
                    return None;
                }
            }
            path.beta *= weight / q;
        }
        // ---- emission; the VPL sum (light that VPLs bring) follows in the gather ---------------
        if emits && w.emit > 0.0 {
            path.total += path.beta * w.emit * material.emission;
        }
        Some(Vertex {
            hit: v,
            bsdf,
            wo,
            weights: w,
            gathers: connectable && w.connect > 0.0,
        })
    }

    /// The second half of a camera-path vertex: one lobe sampled, a chain lobe continuing the
    /// chain, a connectable one the residual ray; false when the path ends here. Always inlined
    /// into the octet's AVX2 code: with `LobeSplit::sample` inlined into it, the compiler left it
    /// out of line, compiled for baseline x86-64 (6 % of `ir`'s time in perf).
    #[inline(always)]
    fn leave(
        &self,
        pass: &VplPass,
        path: &mut CameraPath,
        vertex: &Vertex,
        stream: &mut SampleStream,
        depth: u32,
    ) -> bool {
        if !(self.compensates() || self.chains) {
            return false;
        }
        let (v, bsdf, wo, w) = (&vertex.hit, &vertex.bsdf, vertex.wo, &vertex.weights);
        // A residual ray that can hit nothing within its range adds exactly 0: not traced, and
        // its sample values not drawn (they are fixed dimensions, so no other value moves).
        if let Some(reach) = &self.reach {
            if reach.misses_everything(v.triangle, v.p, wo.dot(v.ng) >= 0.0) {
                path.residual_skipped += 1;
                return false;
            }
        }
        let (u_lobe, u_dir) = vertex_samples(stream, depth, bsdf.sample_inputs());
        let frame = Frame::from_normal(v.ns);
        let wo_local = frame.to_local(wo);
        let Some(ls) = self
            .split
            .sample(bsdf, wo_local, u_lobe, u_dir, TransportMode::Radiance)
        else {
            return false;
        };
        let dir = frame.to_world(ls.wi);
        // Reflection stays on the side it is seen from (glass may cross).
        if !bsdf.has_delta() && dir.dot(v.ng) * wo.dot(v.ng) <= 0.0 {
            return false;
        }
        let camera_seen = matches!(path.link, Link::Camera);
        let (weight, next, t_max) = if ls.chain {
            match w.chain {
                Some(c) => (ls.weight * c, Link::Through, f32::INFINITY),
                None => {
                    let camera_density = match path.link {
                        Link::Pending { camera_density } => camera_density,
                        Link::Connectable {
                            seen: Some(density),
                            ..
                        } => density,
                        _ => 0.0,
                    };
                    (ls.weight, Link::Pending { camera_density }, f32::INFINITY)
                }
            }
        } else {
            path.residual += 1;
            let cos_from = ls.wi.z.abs();
            let gathers = self.chains
                && !(camera_seen && self.caustics.strategy == CausticStrategy::LightTracing);
            let range = if self.compensates() {
                residual_range(cos_from, self.bound)
            } else {
                0.0
            };
            // The caustic MIS weight needs the camera-side density only where some chain lobe
            // can follow.
            let seen =
                (camera_seen && self.chains && self.caustics.strategy == CausticStrategy::Mis)
                    .then(|| self.camera_seen_density(pass, bsdf, v, wo, wo_local, ls.wi));
            (
                ls.weight * w.connect,
                Link::Connectable {
                    from: v.p,
                    cos_from,
                    seen,
                    camera_seen,
                },
                if gathers { f32::INFINITY } else { range },
            )
        };
        if !(weight.max_element() > 0.0) {
            return false;
        }
        // Refraction scales radiance by (η_i/η_t)² and back on leaving; a smooth dielectric
        // loses no energy, so its steps are not rouletted (pbrt's etaScale, in effect).
        let follows = if matches!(bsdf, crate::material::Bsdf::Dielectric(_)) {
            1.0
        } else {
            weight.max_element()
        };
        path.step = (weight, follows, depth);
        path.link = next;
        path.ray = Ray::spawn_bounded(v.p, v.ng, dir, t_max);
        true
    }

    /// S p_C for a camera-seen vertex y and its connectable-lobe direction `wi_local`.
    fn camera_seen_density(
        &self,
        pass: &VplPass,
        bsdf: &crate::material::Bsdf,
        y: &SurfaceHit,
        wo: Vec3,
        wo_local: Vec3,
        wi_local: Vec3,
    ) -> f64 {
        let Some((_, importance)) = pass.camera.as_ref().and_then(|c| c.project(y.p)) else {
            return 0.0;
        };
        let p_cam = importance * wo.dot(y.ng).abs();
        let pdf = self.split.pdf_connectable(bsdf, wo_local, wi_local);
        self.caustics.camera_density(p_cam, pdf, wi_local.z)
    }

    /// The weights of vertex `v`'s contributions, from how it was reached.
    fn weights(&self, scene: &Scene, link: &Link, v: &SurfaceHit, wo: Vec3) -> Weights {
        match *link {
            Link::Camera | Link::Through => Weights {
                emit: 1.0,
                connect: 1.0,
                chain: Some(1.0),
            },
            Link::Connectable {
                from,
                cos_from,
                seen,
                camera_seen,
            } => {
                // What bounding removed: max{G−b,0}/G, within the range where G can exceed b.
                let d2 = (v.p - from).length_squared();
                let range = residual_range(cos_from, self.bound);
                let residual = if self.compensates() && d2 < range * range {
                    residual_weight(geometric_term(cos_from, wo.dot(v.ns), d2), self.bound)
                } else {
                    0.0
                };
                let chain = match (camera_seen, self.caustics.strategy, seen) {
                    (false, _, _) | (true, CausticStrategy::Gathering, _) => Some(1.0),
                    (true, CausticStrategy::LightTracing, _) => Some(0.0),
                    (true, CausticStrategy::Mis, Some(_)) => None,
                    (true, CausticStrategy::Mis, None) => Some(0.0),
                };
                Weights {
                    emit: residual,
                    connect: residual,
                    chain,
                }
            }
            Link::Pending { camera_density } => {
                // v is the chain origin z of whatever light it contributes.
                let mis = &self.caustics;
                let emitter =
                    scene.lights().light_of_triangle(v.triangle).and_then(|l| {
                        match scene.lights().lights()[l] {
                            crate::light::Light::Area(a) => Some(scene.lights().pmf(l) / a.area),
                            _ => None,
                        }
                    });
                let weight = |density: Option<f32>| {
                    mis.camera_weight(camera_density, mis.light_density(density))
                };
                Weights {
                    emit: emitter.map_or(0.0, |d| weight(Some(d))),
                    // A surface origin z: light tracing's alone (see `crate::vpl::caustics`).
                    connect: weight(None),
                    chain: None,
                }
            }
        }
    }

    /// Σ_j L_j f_c V min{G, b} over VPL subset `subset` at each vertex that gathers (connectable
    /// lobes at both ends), toward its `wo`; 0 for the others.
    ///
    /// The shadow rays go VPL-major: for each VPL, one ray from every receiver, so a packet of 8
    /// holds rays from neighbouring receivers to one VPL (see docs/performance.md for the two
    /// orders measured). Each receiver still sums its VPLs in subset order.
    #[inline(always)]
    fn vpl_sums(
        &self,
        scene: &Scene,
        pass: &VplPass,
        subset: usize,
        vertices: &[Option<Vertex>],
        cull_number: f32,
        (table, segments): &mut GatherScratch,
        counts: &mut RayCounts,
    ) -> [Vec3; LANES] {
        let mut receivers: [Option<Receiver>; LANES] = [None; LANES];
        // Diffuse receivers, whose uniform-VPL contributions are computed lane-parallel.
        let mut lanes = ReceiverLanes::default();
        // And the Phong lobes of glossy receivers, where there are any.
        let mut phong: Option<PhongLanes> = None;
        let mut any = false;
        for (l, (r, v)) in receivers.iter_mut().zip(vertices).enumerate() {
            if let Some(v) = v.as_ref().filter(|v| v.gathers) {
                let receiver = Receiver::new(v, &self.split);
                receiver.set_lane(l, &mut lanes, &mut phong);
                *r = Some(receiver);
                any = true;
            }
        }
        if !any {
            return [Vec3::ZERO; LANES];
        }
        // ---- every unoccluded contribution: a row per VPL, a lane per receiver --------------
        let vpls = pass.subset(subset);
        // Receivers whose contributions are computed one at a time: all of them for a VPL whose
        // rows are not lanes, the ones that are not lanes (`Receiver::set_lane`) for the others.
        let mut every = 0u8;
        let mut scalar = 0u8;
        for (lane, r) in receivers.iter().enumerate() {
            if r.is_some() {
                every |= 1 << lane;
                if lanes.active[lane] == 0 {
                    scalar |= 1 << lane;
                }
            }
        }
        // A VPL without a uniform view (one that radiates nothing worth a ray, or any VPL of a
        // pass built without views) takes the general path, unless it is on a Phong lobe or is
        // a point or spot light's.
        let (uniform, phong_vpls) = (pass.subset_uniform(subset), pass.subset_phong(subset));
        let lights = scene.lights().lights();
        let cpu = Avx2::detect();
        // Uniform VPLs' rows two at a time in 16 lanes where the CPU has AVX-512 and every
        // receiver is a diffuse lane (bitwise the same rows).
        let pairs = Avx512::detect().filter(|_| scalar == 0 && phong.is_none());
        let (live_rows, value_rows, y_rows) = table.row_slices(vpls.len());
        // Rows of Phong lobes compiled for AVX-512 as well (f64 cosines and powers 8 lanes per
        // instruction), bitwise the same.
        let lobes = phong.is_some() || !phong_vpls.is_empty();
        simd::with_avx512_if(
            lobes,
            #[inline(always)]
            || {
                let mut j = 0;
                while j < vpls.len() {
                    if let Some(wide) = pairs {
                        j += uniform_row_pairs(
                            wide,
                            uniform.get(j..).unwrap_or(&[]),
                            &lanes,
                            self.bound,
                            &mut live_rows[j..],
                            &mut value_rows[j..],
                            &mut y_rows[j..],
                        );
                        if j >= vpls.len() {
                            break;
                        }
                    }
                    let (vpl, live, value, y) = (
                        &vpls[j],
                        &mut live_rows[j],
                        &mut value_rows[j],
                        &mut y_rows[j],
                    );
                    j += 1;
                    // The VPL's lane form: uniform, on a Phong lobe, or a point or spot light's.
                    let delta;
                    let source = match uniform.get(j - 1).and_then(Option::as_ref) {
                        Some(u) => Some(LobeSource::Uniform(u)),
                        None => match phong_vpls.get(j - 1).and_then(Option::as_ref) {
                            Some(p) => Some(LobeSource::Phong(p)),
                            None => {
                                delta = DeltaVpl::of(vpl, lights);
                                delta.as_ref().map(LobeSource::Delta)
                            }
                        },
                    };
                    let one_by_one = match source {
                        // At diffuse lanes only: the uniform row in AVX2.
                        Some(LobeSource::Uniform(u)) if phong.is_none() => {
                            uniform_row(cpu, u, &lanes, self.bound, live, value, y);
                            scalar
                        }
                        // A lobe at either end, or a delta VPL: in lanes too, but for the
                        // receivers that are not lanes.
                        Some(source) => {
                            let (b, phong) = (self.bound, phong.as_ref());
                            lobe_contributions(source, &lanes, phong, b, live, value);
                            *y = row_luminance(live, value);
                            scalar
                        }
                        None => {
                            *live = [0; LANES];
                            every
                        }
                    };
                    // Nothing computed one at a time: the row's function wrote its luminance.
                    // (A VPL of the general path never stops here: `every` has a bit, `any`
                    // above.)
                    if one_by_one == 0 {
                        continue;
                    }
                    for lane in set_bits(one_by_one) {
                        let Some(r) = &receivers[lane] else { continue };
                        if let Some(c) = self.unoccluded_contribution(scene, vpl, r) {
                            live[lane] = LIVE;
                            value[0][lane] = c.x;
                            value[1][lane] = c.y;
                            value[2][lane] = c.z;
                        }
                    }
                    // The lanes computed one at a time change the row's luminance.
                    *y = row_luminance(live, value);
                }
            },
        );
        // ---- shadow-ray culling: weak contributions traced with probability p, weighted 1/p --
        if self.shadow_cull > 0.0 {
            table.cull(self.shadow_cull, cull_number);
        } else {
            table.select_all();
        }
        // ---- visibility: the traced rows' segments, row by row, straight into packets --------
        let origins = receivers.map(|r| r.map_or(Vec3::ZERO, |r| r.origin));
        segments.clear();
        for (j, lanes) in table.traced() {
            let target = vpls[j].target;
            for lane in set_bits(lanes) {
                segments.push(origins[lane], target);
            }
        }
        counts.shadow += segments.len() as u64;
        scene.occlude_segments(segments);
        let mut sums = table.sums(|i| segments.occluded(i));
        let scale = pass.subsets() as f32;
        for s in &mut sums {
            *s *= scale;
        }
        sums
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
    #[inline]
    fn unoccluded_contribution(&self, scene: &Scene, vpl: &Vpl, y: &Receiver) -> Option<Vec3> {
        // A uniform VPL at a diffuse receiver: the lanes' own function, so the same bits. (The
        // receiver is tested first: the receivers that take this path for every VPL need no
        // uniform view.) The gather computes a Phong lane's contributions by
        // `lobe_contributions`; this general path agrees with it up to rounding (tested).
        if let Some(albedo) = y.diffuse {
            if let Some(u) = UniformVpl::of(vpl) {
                let (exists, c) =
                    uniform_contribution(&u, &y.point(), albedo.to_array(), self.bound);
                return exists.then(|| Vec3::from_array(c));
            }
            // A point or spot light's VPL: the lanes' geometry, likewise.
            if let Some(x) = DeltaVpl::of(vpl, scene.lights().lights()) {
                let (geometry, radiated) = delta_geometry(&x, &y.point());
                let (worth, c) = bounded_value(radiated, albedo.to_array(), geometry.g);
                let exists = geometry.exists & contributes(radiated) & contributes(albedo);
                return (exists & worth).then(|| Vec3::from_array(c));
            }
        }
        let d = vpl.p - y.p;
        let d2 = d.length_squared();
        if !(d2 > 0.0) {
            return None; // a VPL exactly on y: a set of measure zero, and no direction.
        }
        let w = d / d2.sqrt();
        // The receiver reflects only on the side it is seen from.
        if w.dot(y.ng) * y.side <= 0.0 {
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
                let fv = self
                    .split
                    .eval_connectable(&bsdf, f.to_local(-w), f.to_local(wi));
                (vpl.flux * fv, (-w).dot(f.n), true)
            }
        };
        if !contributes(radiated) {
            return None;
        }
        // A diffuse receiver: ρ/π on the side it is seen from, without a frame change.
        let f_y = match y.diffuse {
            Some(f) if cos_y * y.wo_local.z > 0.0 => f,
            Some(_) => return None,
            None => self
                .split
                .eval_connectable(&y.bsdf, y.wo_local, y.frame.to_local(w)),
        };
        if !contributes(f_y) {
            return None;
        }
        let g = geometric_term(cos_x, cos_y, d2);
        let g = if bounded {
            self.bounded_geometric_term(g)
        } else {
            g
        };
        // Non-finite values are kept (and counted by the render loop), never dropped.
        let value = radiated * f_y * g;
        contributes(value).then_some(value)
    }
}

/// The lobe choice and direction numbers of camera-path vertex `depth`, each from its own fixed
/// dimension, drawn only where the BSDF reads it (0 otherwise: the value is not used); a value
/// left undrawn shifts nothing.
#[inline]
fn vertex_samples(
    stream: &mut SampleStream,
    depth: u32,
    inputs: crate::material::SampleInputs,
) -> (f32, glam::Vec2) {
    let u_lobe = if inputs.lobe {
        stream.seek(dim::bounce(depth) + dim::BSDF_LOBE);
        stream.next_1d()
    } else {
        0.0
    };
    let u_dir = if inputs.direction {
        stream.seek(dim::bounce(depth) + dim::BSDF_DIRECTION);
        stream.next_2d()
    } else {
        glam::Vec2::ZERO
    };
    (u_lobe, u_dir)
}

#[cfg(test)]
mod tests {
    use super::super::gather::{
        bounded_value, lane_mask, mask_of, uniform_contributions, uniform_geometry,
    };
    use super::*;
    use crate::vpl::PhongVpl;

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
        assert_eq!(residual_range(1.0, b), 100.0);
    }

    fn cornell(bounding: Bounding, bound: Option<f32>) -> (Scene, InstantRadiosity) {
        let scene = Scene::embedded("cornell-box").unwrap();
        let settings = IrSettings {
            bound,
            ..Default::default()
        };
        let ir = InstantRadiosity::new(bounding, &settings, &scene, (8, 8)).unwrap();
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

    fn vertex(hit: SurfaceHit, bsdf: crate::material::Bsdf, wo: Vec3) -> Vertex {
        Vertex {
            hit,
            bsdf,
            wo,
            weights: Weights {
                emit: 1.0,
                connect: 1.0,
                chain: Some(1.0),
            },
            gathers: true,
        }
    }

    #[test]
    fn lane_masks_gather_the_live_lanes_and_set_bits_lists_them() {
        for m in 0..=255u8 {
            let live: [bool; LANES] = std::array::from_fn(|l| m >> l & 1 == 1);
            assert_eq!(lane_mask(&live.map(mask_of)), m);
            let lanes: Vec<usize> = set_bits(m).collect();
            let expected: Vec<usize> = (0..LANES).filter(|&l| live[l]).collect();
            assert_eq!(lanes, expected);
        }
    }

    #[test]
    fn culling_keeps_each_receivers_expected_sum() {
        // Two receivers of one octet: lane 0 with a dominant term (row 3) and many weak ones,
        // lane 5 with four equal terms (rows 0, 3, 6, 9; each 1/4 of its sum, none below t·C
        // for t < 1/4), and the decisions averaged over u on a fine grid: the expectation over u
        // of what is kept is each lane's sum, a row is kept or dropped in all its lanes at once,
        // and a row strong in any lane is always kept, unweighted.
        let settings = IrSettings {
            shadow_cull: Some(0.2),
            ..Default::default()
        };
        let scene = Scene::embedded("cornell-box").unwrap();
        let ir = InstantRadiosity::new(Bounding::Compensated, &settings, &scene, (8, 8)).unwrap();
        let mut table = ContributionTable::default();
        for j in 0..12 {
            let weak = Vec3::new(0.01, 0.02, 0.005) * (1.0 + j as f32);
            let c = if j == 3 { Vec3::splat(5.0) } else { weak };
            let mut live = [false; LANES];
            let mut value = [[0.0f32; LANES]; 3];
            live[0] = true;
            (value[0][0], value[1][0], value[2][0]) = (c.x, c.y, c.z);
            if j % 3 == 0 {
                live[5] = true;
                (value[0][5], value[1][5], value[2][5]) = (0.25, 0.25, 0.25);
            }
            table.push(live, value);
        }
        let sum = |t: &ContributionTable, lane: usize| -> Vec3 {
            (0..t.live.len())
                .filter(|&j| t.is_live(j, lane))
                .map(|j| t.get(j, lane))
                .sum()
        };
        let count =
            |t: &ContributionTable, lane: usize| t.live.iter().filter(|l| l[lane] != 0).count();
        let (expected0, expected5) = (sum(&table, 0).as_dvec3(), sum(&table, 5).as_dvec3());
        let n = 20_000;
        let (mut mean0, mut mean5, mut traced) = (glam::DVec3::ZERO, glam::DVec3::ZERO, 0usize);
        for i in 0..n {
            let mut kept = table.clone();
            kept.cull(ir.shadow_cull, (i as f32 + 0.5) / n as f32);
            for (before, after) in table.live.iter().zip(&kept.live) {
                assert!(
                    *after == [0; LANES] || after == before,
                    "a row is kept or dropped whole"
                );
            }
            for j in [0, 3, 6, 9] {
                assert_eq!(kept.live[j], table.live[j], "row {j} is strong in lane 5");
                assert_eq!(kept.get(j, 0), table.get(j, 0), "and not reweighted");
            }
            traced += count(&kept, 0) + count(&kept, 5);
            mean0 += sum(&kept, 0).as_dvec3() / n as f64;
            mean5 += sum(&kept, 5).as_dvec3() / n as f64;
        }
        for (mean, expected) in [(mean0, expected0), (mean5, expected5)] {
            assert!(
                (mean - expected).abs().max_element() <= 1e-3 * expected.max_element(),
                "{mean} vs {expected}"
            );
        }
        // The 8 rows weak in lane 0 alone (0.15 of its sum together, t·C = 0.2·C) are mostly
        // not traced: of 16 contributions, the 8 of the strong rows and 0.75 on average of the
        // rest.
        let per_gather = traced as f64 / n as f64;
        assert!(
            per_gather > 8.0 && per_gather < 9.0,
            "{per_gather} rays per gather"
        );
    }

    /// Culls `table` (threshold `t`) at each culling number of a fine grid, resolves it with
    /// lane l seeing row j's VPL when `seen(j, l)`, and returns each of lanes 0–3's mean
    /// against its Σ c V (the largest relative difference), the smallest channel of any
    /// estimate, and lane 0's variance (green) with the control variate and with the plain
    /// roulette's Σ_kept c V / p.
    fn control_variate_over_u(
        table: &ContributionTable,
        t: f32,
        seen: impl Fn(usize, usize) -> bool + Copy,
    ) -> (f64, f32, f64, f64) {
        let rows = table.live.len();
        let expected: Vec<glam::DVec3> = (0..4)
            .map(|l| {
                (0..rows)
                    .filter(|&j| table.is_live(j, l) && seen(j, l))
                    .map(|j| table.get(j, l).as_dvec3())
                    .sum()
            })
            .collect();
        let n = 20_000;
        let mut mean = [glam::DVec3::ZERO; 4];
        let mut smallest = f32::INFINITY;
        let [mut square, mut plain_mean, mut plain_square] = [0.0f64; 3];
        for i in 0..n {
            let mut kept = table.clone();
            kept.cull(t, (i as f32 + 0.5) / n as f32);
            let occluded: Vec<bool> = kept
                .traced()
                .flat_map(|(j, lanes)| set_bits(lanes).map(move |l| !seen(j, l)))
                .collect();
            let sums = kept.sums(|i| occluded[i]);
            for l in 0..4 {
                smallest = smallest.min(sums[l].min_element());
                mean[l] += sums[l].as_dvec3() / n as f64;
            }
            let plain: f64 = kept
                .traced()
                .filter(|&(j, lanes)| lanes & 1 != 0 && seen(j, 0))
                .map(|(j, _)| kept.get(j, 0).y as f64)
                .sum();
            square += (sums[0].y as f64).powi(2) / n as f64;
            plain_mean += plain / n as f64;
            plain_square += plain * plain / n as f64;
        }
        let scale = expected.iter().map(|e| e.max_element()).fold(0.0, f64::max);
        let error = (0..4)
            .map(|l| (mean[l] - expected[l]).abs().max_element() / scale)
            .fold(0.0, f64::max);
        (
            error,
            smallest,
            square - mean[0].y * mean[0].y,
            plain_square - plain_mean * plain_mean,
        )
    }

    /// 40 rows for lanes 0–3: row 0 strong in every lane (`strong(l)`), the others weak terms
    /// of five sizes.
    fn table_of_weak_rows(strong: impl Fn(usize) -> Vec3) -> ContributionTable {
        let mut table = ContributionTable::default();
        for j in 0..40 {
            let mut live = [false; LANES];
            let mut value = [[0.0f32; LANES]; 3];
            for l in 0..4 {
                let c = if j == 0 {
                    strong(l)
                } else {
                    Vec3::new(0.02, 0.05, 0.01) * (1.0 + (j * 7 % 5) as f32)
                };
                live[l] = true;
                (value[0][l], value[1][l], value[2][l]) = (c.x, c.y, c.z);
            }
            table.push(live, value);
        }
        table
    }

    #[test]
    fn culling_as_a_control_variate_keeps_the_mean_and_is_never_negative() {
        // Lane 0 sees every VPL, lane 1 only the strong one (α = 1, every kept weak ray
        // blocked: where the estimate could go negative), lane 2 every third, lane 3 none
        // (α = 0, the plain roulette). Threshold 0.2, the weak rows 3/4 of each lane's sum.
        let seen = |j: usize, l: usize| match l {
            0 => true,
            1 => j == 0,
            2 => j % 3 == 0,
            _ => false,
        };
        // Equal lanes: a kept weak row gives every lane t·C, so the bound is tight, α = 1 is
        // kept, and lane 0, which sees its VPLs, has next to no variance from the roulette.
        let equal = table_of_weak_rows(|_| Vec3::new(2.0, 1.5, 1.0));
        let (error, smallest, variance, plain) = control_variate_over_u(&equal, 0.2, seen);
        assert!(error < 2e-3, "mean off by {error} of the largest sum");
        assert!(smallest >= 0.0, "an estimate of {smallest}");
        assert!(
            plain > 0.01 && variance < 1e-3 * plain,
            "lane 0 sees its VPLs: variance {variance} against the plain roulette's {plain}"
        );
        // Lane 1's strong term small (its row strong through the other lanes): unbounded,
        // α = 1 would give it negative estimates; the bound lowers α, the mean stays.
        let small = table_of_weak_rows(|l| {
            if l == 1 {
                Vec3::new(0.1, 0.05, 0.08)
            } else {
                Vec3::new(2.0, 1.5, 1.0)
            }
        });
        let (error, smallest, _, _) = control_variate_over_u(&small, 0.2, seen);
        assert!(error < 2e-3, "mean off by {error} of the largest sum");
        assert!(smallest >= 0.0, "an estimate of {smallest}");
    }

    /// Receivers: camera hits of an 8×8 film of the Cornell box (diffuse walls, blocks and the
    /// light), plus the VPL positions themselves (distance 0, and VPLs on the receiver's own
    /// wall: G = 0); VPLs: four passes' worth, emitter and surface ones.
    fn cornell_pairs() -> (Scene, InstantRadiosity, Vec<Vpl>, Vec<Vertex>) {
        let (scene, ir) = cornell(Bounding::Compensated, None);
        let (vpls, receivers) = pairs_in(&scene, &ir);
        (scene, ir, vpls, receivers)
    }

    /// The VPLs of 4 passes of `scene` at 8² and receivers: the surfaces its camera sees at
    /// those 64 pixels, and 16 points at the first VPLs (receivers in creases and corners).
    fn pairs_in(scene: &Scene, ir: &InstantRadiosity) -> (Vec<Vpl>, Vec<Vertex>) {
        let sampler = Sampler::new(crate::sampling::SamplerKind::Sobol, 7, (8, 8));
        let camera = Camera::new(scene.camera(), 8, 8).unwrap();
        let vpls: Vec<Vpl> = (0..4)
            .flat_map(|p| ir.prepare_pass(scene, &sampler, &camera, p).vpls)
            .collect();
        let mut receivers = Vec::new();
        for i in 0..64 {
            let ray =
                camera.generate_ray(glam::Vec2::new((i % 8) as f32 + 0.5, (i / 8) as f32 + 0.5));
            if let Some(hit) = scene.intersect(&ray) {
                receivers.push(vertex(hit, scene.bsdf_at(&hit), -ray.dir.normalize()));
            }
        }
        for v in vpls.iter().take(16) {
            let hit = SurfaceHit {
                p: v.p,
                ng: v.ng,
                ns: v.frame.n,
                ..receivers[0].hit
            };
            receivers.push(vertex(hit, receivers[0].bsdf, v.ng));
        }
        (vpls, receivers)
    }

    /// That `a`, a contribution of `vpl` at `r` by the general path, is `b` up to the rounding
    /// of the two forms of G, and `extra` more (relative). The forms round differently: each
    /// cosine's dot product has an absolute error of a few ε (|d| |n| = 1 after normalising),
    /// so a relative error of a few ε / |cos| at grazing angles.
    fn assert_near_general_path(a: Vec3, b: Vec3, vpl: &Vpl, r: &Receiver, extra: f32) {
        let w = (vpl.p - r.p).as_dvec3().normalize();
        let cos_x = w.dot(vpl.frame.n.as_dvec3()).abs() as f32;
        let cos_y = w.dot(r.ns.as_dvec3()).abs() as f32;
        let relative = 8.0 * f32::EPSILON * (2.0 + 1.0 / cos_x + 1.0 / cos_y) + extra;
        assert!(
            (a - b).abs().max_element() <= relative * b.max_element(),
            "{a} against {b}: VPL at {}, receiver at {}",
            vpl.p,
            r.p
        );
    }

    /// `receivers` as Phong surfaces: k_d their albedo, k_s 0.2, Phong exponent `exponent`.
    fn phong_copies(receivers: &[Vertex], exponent: f32) -> Vec<Vertex> {
        receivers
            .iter()
            .map(|v| {
                let crate::material::Bsdf::Diffuse(d) = v.bsdf else {
                    panic!("Cornell box receivers are diffuse")
                };
                let glossy = crate::material::Glossy::new(d.albedo, Vec3::splat(0.2), exponent);
                vertex(v.hit, crate::material::Bsdf::Glossy(glossy), v.wo)
            })
            .collect()
    }

    /// `receivers`, two of every three as Phong surfaces with connectable lobes of exponents 20
    /// and 7.3, so that octets mix them with diffuse lanes.
    fn mixed_phong(receivers: &[Vertex]) -> Vec<Vertex> {
        let (phong20, phong7) = (phong_copies(receivers, 20.0), phong_copies(receivers, 7.3));
        (0..receivers.len())
            .map(|i| [receivers[i], phong20[i], phong7[i]][i % 3])
            .collect()
    }

    #[test]
    fn delta_lanes_are_the_general_path() {
        // The Cornell box with a point light and a spot light (a cone of 40°, falloff from
        // 25°) added, its receivers diffuse, and as Phong surfaces (exponents 20 and 7.3) mixed
        // in octets with diffuse ones; the lights' emitter VPLs, and copies of them moved about
        // the box. Each lane's contribution is, at a diffuse receiver, bitwise the formula of
        // the general per-receiver path these VPLs took before they were lanes (written out
        // here), and at a Phong receiver that formula with `Glossy::eval` up to rounding.
        let mut desc = crate::scene::load::load_embedded("cornell-box").unwrap();
        desc.point_lights.push(crate::light::PointLightDesc {
            position: Vec3::new(278.0, 400.0, 279.5),
            intensity: Vec3::new(4e5, 3e5, 1.5e5),
        });
        desc.spot_lights.push(crate::light::SpotLightDesc {
            position: Vec3::new(278.0, 540.0, 279.5),
            target: Vec3::new(200.0, 0.0, 250.0),
            intensity: Vec3::new(9e5, 7e5, 4e5),
            cone_angle_degrees: 40.0,
            falloff_start_degrees: 25.0,
        });
        let scene = Scene::new(desc).unwrap();
        let ir = InstantRadiosity::new(
            Bounding::Compensated,
            &IrSettings::default(),
            &scene,
            (8, 8),
        )
        .unwrap();
        let (vpls, mut receivers) = pairs_in(&scene, &ir);
        // And the receivers with shading normals tilted by 35° (as interpolated normals are),
        // so that the side y is seen from and the side it reflects on are separate tests.
        let tilted: Vec<Vertex> = receivers
            .iter()
            .map(|v| {
                let along = v.hit.ng.any_orthonormal_vector();
                let ns = (v.hit.ng + 0.7 * along).normalize();
                vertex(SurfaceHit { ns, ..v.hit }, v.bsdf, v.wo)
            })
            .collect();
        receivers.extend(tilted);
        let lights = scene.lights().lights();
        let template = vpls[0];
        let mut deltas = Vec::new();
        for (i, light) in lights.iter().enumerate() {
            let at = match light {
                crate::light::Light::Point(l) => l.position,
                crate::light::Light::Spot(l) => l.position,
                crate::light::Light::Area(_) => continue,
            };
            for k in 0..6 {
                let kind = VplKind::Emitter {
                    light: i as u32,
                    delta: true,
                };
                let offset = Vec3::new(37.0, -91.0, 53.0) * k as f32;
                let flux = Vec3::new(0.7, 1.0, 1.3) * (1.0 + k as f32);
                deltas.push(Vpl {
                    p: at - offset,
                    kind,
                    flux,
                    uniform: None,
                    ..template
                });
            }
        }
        assert_eq!(deltas.len(), 12, "a point and a spot light");
        // What the general path computed for a delta VPL, before it used the lanes' geometry.
        let general = |vpl: &Vpl, r: &Receiver, f: &dyn Fn(Vec3) -> Option<Vec3>| {
            let VplKind::Emitter { light, .. } = vpl.kind else {
                unreachable!()
            };
            let d = vpl.p - r.p;
            let d2 = d.length_squared();
            if !(d2 > 0.0) {
                return None;
            }
            let w = d / d2.sqrt();
            if w.dot(r.ng) * r.side <= 0.0 {
                return None;
            }
            let cos_y = w.dot(r.ns);
            let e = vpl.flux * lights[light as usize].emitted_toward(vpl.p, -w);
            if !contributes(e) {
                return None;
            }
            let f_y = f(w).filter(|f| contributes(*f))?;
            let value = e * f_y * geometric_term(1.0, cos_y, d2);
            contributes(value).then_some(value)
        };
        let lane = |v: &[[f32; LANES]; 3], l: usize| Vec3::new(v[0][l], v[1][l], v[2][l]);
        let mixed = mixed_phong(&receivers);
        let (mut contributing, mut glossy, mut cut) = (0, 0, 0);
        for octet in receivers.chunks(LANES).chain(mixed.chunks(LANES)) {
            let scalar: Vec<Receiver> = octet.iter().map(|v| Receiver::new(v, &ir.split)).collect();
            let (mut lanes, mut phong) = (ReceiverLanes::default(), None);
            for (l, r) in scalar.iter().enumerate() {
                r.set_lane(l, &mut lanes, &mut phong);
            }
            for vpl in &deltas {
                let x = DeltaVpl::of(vpl, lights).unwrap();
                let (mut live, mut value) = ([0; LANES], [[f32::NAN; LANES]; 3]);
                let row = LobeSource::Delta(&x);
                lobe_contributions(
                    row,
                    &lanes,
                    phong.as_ref(),
                    ir.bound(),
                    &mut live,
                    &mut value,
                );
                for (l, (v, r)) in octet.iter().zip(&scalar).enumerate() {
                    let got = (live[l] != 0).then(|| lane(&value, l));
                    let scalar_path = ir.unoccluded_contribution(&scene, vpl, r);
                    match v.bsdf {
                        crate::material::Bsdf::Glossy(g) => {
                            let want =
                                general(vpl, r, &|w| Some(g.eval(r.wo_local, r.frame.to_local(w))));
                            assert_eq!(got.is_some(), want.is_some(), "lane {l}, {}", vpl.p);
                            assert_eq!(scalar_path.is_some(), want.is_some());
                            if let (Some(a), Some(b)) = (got, want) {
                                let error = (a - b).abs().max_element();
                                assert!(error <= 1e-5 * b.max_element(), "{a} against {b}");
                                glossy += 1;
                            }
                        }
                        _ => {
                            let albedo = r.diffuse.unwrap();
                            let want = general(vpl, r, &|w| {
                                (w.dot(r.ns) * r.wo_local.z > 0.0).then_some(albedo)
                            });
                            let bits = |c: Option<Vec3>| c.map(|c| c.to_array().map(f32::to_bits));
                            assert_eq!(bits(got), bits(want), "lane {l}, VPL at {}", vpl.p);
                            assert_eq!(bits(scalar_path), bits(want), "the general path");
                            contributing += want.is_some() as u32;
                            // Seen and lit but for the spot's cone.
                            let d = vpl.p - r.p;
                            cut += (want.is_none()
                                && d.dot(r.ng) * r.side > 0.0
                                && d.dot(r.ns) * r.wo_local.z > 0.0)
                                as u32;
                        }
                    }
                }
            }
        }
        assert!(
            contributing > 500 && glossy > 300 && cut > 50,
            "{contributing} diffuse and {glossy} glossy contributions, {cut} cut by the cone"
        );
    }

    #[test]
    fn phong_lanes_are_the_glossy_bsdf() {
        // The Cornell box's receivers, two of every three as Phong surfaces with a connectable
        // lobe (exponents 20 and 7.3, so octets mix them with diffuse lanes), and its VPLs, then
        // its surface VPLs as Phong ones (exponent 12.6): each lane's contribution is what
        // `Glossy::eval` gives at both ends' local directions with the pair's uniform geometry,
        // bitwise where the exponents are integers (a diffuse receiver's, from a uniform VPL,
        // bitwise its `uniform_contributions` value), and agrees with the general path up to
        // rounding.
        let (scene, ir, vpls, receivers) = cornell_pairs();
        let mixed = mixed_phong(&receivers);
        let vpl_lobe = crate::material::Glossy::new(Vec3::splat(0.5), Vec3::splat(0.3), 12.6);
        let phong_vpls: Vec<Vpl> = vpls
            .iter()
            .filter_map(|v| match v.kind {
                VplKind::Surface { wi, .. } => Some(Vpl {
                    kind: VplKind::Surface {
                        bsdf: crate::material::Bsdf::Glossy(vpl_lobe),
                        wi,
                    },
                    uniform: None,
                    ..*v
                }),
                VplKind::Emitter { .. } => None,
            })
            .collect();
        let bits = |c: Option<Vec3>| c.map(|c| c.to_array().map(f32::to_bits));
        let lane = |v: &[[f32; LANES]; 3], l: usize| Vec3::new(v[0][l], v[1][l], v[2][l]);
        let (mut compared, mut contributing) = ([0; 2], [0; 2]);
        let mut exact_or_not = [0usize; 2];
        for octet in mixed.chunks(LANES) {
            let scalar: Vec<Receiver> = octet.iter().map(|v| Receiver::new(v, &ir.split)).collect();
            let (mut lanes, mut phong) = (ReceiverLanes::default(), None);
            for (l, r) in scalar.iter().enumerate() {
                r.set_lane(l, &mut lanes, &mut phong);
            }
            let phong = phong.expect("Phong receivers in every octet");
            for vpl in vpls.iter().chain(&phong_vpls) {
                let (uniform, source) = (UniformVpl::of(vpl), PhongVpl::of(vpl, &ir.split));
                let (x, row) = match (&uniform, &source) {
                    (Some(u), _) => (*u, LobeSource::Uniform(u)),
                    (None, Some(p)) => (p.at, LobeSource::Phong(p)),
                    (None, None) => panic!("a VPL the lanes cannot take"),
                };
                let (mut live, mut value) = ([0; LANES], [[f32::NAN; LANES]; 3]);
                lobe_contributions(row, &lanes, Some(&phong), ir.bound(), &mut live, &mut value);
                // The same row compiled for AVX2 and for AVX-512 (the gather's form where the CPU
                // has them): bitwise this baseline build's.
                for wide in [false, true] {
                    let (mut live_w, mut value_w) = ([0; LANES], [[f32::NAN; LANES]; 3]);
                    crate::simd::with_avx2_fma(|| {
                        crate::simd::with_avx512_if(
                            wide,
                            #[inline(always)]
                            || {
                                let (b, l, v) = (ir.bound(), &mut live_w, &mut value_w);
                                lobe_contributions(row, &lanes, Some(&phong), b, l, v)
                            },
                        )
                    });
                    assert_eq!(
                        (live_w, value_w.map(|v| v.map(f32::to_bits))),
                        (live, value.map(|v| v.map(f32::to_bits))),
                        "AVX-512: {wide}"
                    );
                }
                let (mut live_d, mut value_d) = ([0; LANES], [[f32::NAN; LANES]; 3]);
                uniform_contributions(&x, &lanes, ir.bound(), &mut live_d, &mut value_d);
                for (l, (v, r)) in octet.iter().zip(&scalar).enumerate() {
                    let got = (live[l] != 0).then(|| lane(&value, l));
                    let receiver_lobe = match v.bsdf {
                        crate::material::Bsdf::Glossy(g) => Some(g),
                        _ => None,
                    };
                    if receiver_lobe.is_none() && source.is_none() {
                        let want = (live_d[l] != 0).then(|| lane(&value_d, l));
                        assert_eq!(bits(got), bits(want), "diffuse lane {l}, VPL at {}", vpl.p);
                        continue;
                    }
                    let geometry = uniform_geometry(&x, &r.point(), ir.bound());
                    let d = Vec3::from(geometry.d);
                    let f = match receiver_lobe {
                        Some(g) => g.eval(r.wo_local, r.frame.to_local(d)),
                        None => r.diffuse.unwrap(),
                    };
                    let radiated = match (&source, vpl.kind) {
                        (Some(_), VplKind::Surface { wi, .. }) => {
                            let frame = &vpl.frame;
                            vpl.flux * vpl_lobe.eval(frame.to_local(-d), frame.to_local(wi))
                        }
                        _ => x.radiated,
                    };
                    let (worth, c) = bounded_value(radiated, f.to_array(), geometry.g);
                    let want =
                        (geometry.exists && contributes(radiated) && contributes(f) && worth)
                            .then(|| c.into());
                    // Bitwise where every exponent is an integer (the same squarings); else
                    // the lanes' 2^(n log₂ x) is within 1e-11 of `Glossy::eval`'s `powf`, and a
                    // lobe rounded to f32 may differ by an ulp (1.2e-7) at each end.
                    let integers = receiver_lobe.is_none_or(|g| g.exponent.fract() == 0.0)
                        && (source.is_none() || vpl_lobe.exponent.fract() == 0.0);
                    if integers {
                        assert_eq!(bits(got), bits(want), "lane {l}, VPL at {}", vpl.p);
                    } else {
                        assert_eq!(got.is_some(), want.is_some(), "lane {l}, VPL at {}", vpl.p);
                        if let (Some(a), Some(b)) = (got, want) {
                            let off = (a - b).abs().max_element() / b.max_element();
                            assert!(off <= 1e-6, "lane {l}: {a} against {b}");
                        }
                        exact_or_not[1] += 1;
                    }
                    exact_or_not[0] += usize::from(integers);
                    let general = ir.unoccluded_contribution(&scene, vpl, r);
                    assert_eq!(general.is_some(), want.is_some(), "VPL at {}", vpl.p);
                    let phong_vpl = usize::from(source.is_some());
                    if let (Some(a), Some(b)) = (general, want) {
                        // And each cosine's relative error of a few ε raised to its power n.
                        let n = receiver_lobe.map_or(0.0, |g| g.exponent)
                            + if source.is_some() {
                                vpl_lobe.exponent
                            } else {
                                0.0
                            };
                        assert_near_general_path(a, b, vpl, r, 16.0 * n * f32::EPSILON);
                        contributing[phong_vpl] += 1;
                    }
                    compared[phong_vpl] += 1;
                }
            }
        }
        assert!(
            compared.iter().all(|&n| n > 10_000) && contributing.iter().all(|&n| n > 1000),
            "{compared:?} pairs (uniform, Phong VPLs), {contributing:?} contributing"
        );
        assert!(
            exact_or_not.iter().all(|&n| n > 10_000),
            "{exact_or_not:?} pairs with integer exponents, and not"
        );
    }

    #[test]
    fn lane_parallel_contributions_are_bitwise_the_scalar_ones() {
        let (scene, ir, vpls, mut receivers) = cornell_pairs();
        assert!(
            vpls.iter().all(|v| v.uniform.is_some()),
            "Cornell box VPLs radiate uniformly"
        );
        // The same receivers as Phong surfaces whose glossy lobe is a chain lobe: their
        // connectable part is k_d/π, so they are lanes too.
        let phong = phong_copies(&receivers, 2.0 * DEFAULT_NEAR_SPECULAR_EXPONENT);
        receivers.extend(phong);
        let (mut compared, mut contributing) = (0, 0);
        for octet in receivers.chunks(LANES) {
            let mut lanes = ReceiverLanes::default();
            let scalar: Vec<Receiver> = octet.iter().map(|v| Receiver::new(v, &ir.split)).collect();
            for (l, (v, r)) in octet.iter().zip(&scalar).enumerate() {
                let albedo = r.diffuse.expect("a diffuse receiver");
                lanes.set(l, v.hit.p, v.hit.ng, v.hit.ns, r.side, r.wo_local.z, albedo);
            }
            for vpl in &vpls {
                let uniform = UniformVpl::of(vpl).unwrap();
                let (mut mask, mut value) = ([0; LANES], [[f32::NAN; LANES]; 3]);
                uniform_contributions(&uniform, &lanes, ir.bound(), &mut mask, &mut value);
                for (l, r) in scalar.iter().enumerate() {
                    let expected = ir.unoccluded_contribution(&scene, vpl, r);
                    let got =
                        (mask[l] != 0).then(|| Vec3::new(value[0][l], value[1][l], value[2][l]));
                    assert_eq!(
                        got.map(|c| c.to_array().map(f32::to_bits)),
                        expected.map(|c| c.to_array().map(f32::to_bits)),
                        "lane {l}, VPL at {}",
                        vpl.p
                    );
                    // And through the general receiver path (BSDF evaluated in the frame).
                    let general = Receiver {
                        diffuse: None,
                        ..*r
                    };
                    let slow = ir.unoccluded_contribution(&scene, vpl, &general);
                    let slow_vpl = Vpl {
                        uniform: None,
                        ..*vpl
                    };
                    let slowest = ir.unoccluded_contribution(&scene, &slow_vpl, &general);
                    assert_eq!(slow.is_some(), expected.is_some());
                    assert_eq!(slowest.is_some(), expected.is_some());
                    if let (Some(a), Some(b)) = (slowest, expected) {
                        assert_near_general_path(a, b, vpl, r, 0.0);
                    }
                    compared += 1;
                    contributing += expected.is_some() as u32;
                }
            }
        }
        assert!(
            compared > 10_000 && contributing > 1000,
            "{compared} pairs, {contributing} contributing"
        );
    }

    #[test]
    fn residual_rays_left_out_where_nothing_is_in_reach_change_no_bit() {
        // The Cornell box at 32², two passes of 8 camera samples: with the precomputed answers
        // (`ResidualReach`) and without, every pixel value is bitwise the same, and the rays
        // left out are exactly the ones no longer traced.
        let (scene, ir) = cornell(Bounding::Compensated, None);
        assert!(ir.reach.is_some());
        let mut without = ir.clone();
        without.reach = None;
        let (w, h) = (32u32, 32u32);
        let sampler = Sampler::new(crate::sampling::SamplerKind::Sobol, 5, (w, h));
        let camera = Camera::new(scene.camera(), w, h).unwrap();
        let (mut with_counts, mut without_counts) = (RayCounts::default(), RayCounts::default());
        for pass_index in 0..2u64 {
            let pass = ir.prepare_pass(&scene, &sampler, &camera, pass_index);
            for i in 0..w * h {
                let (x, y) = (i % w, i / w);
                for sample in 0..ir.samples_per_pass() {
                    let index = pass_index as u32 * ir.samples_per_pass() + sample;
                    let ray = camera.generate_ray(glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
                    let radiance = |ir: &InstantRadiosity, counts: &mut RayCounts| {
                        let mut stream = sampler.pixel_sample(x, y, index);
                        ir.radiance(&scene, &pass, sample as usize, ray, &mut stream, counts)
                    };
                    let a = radiance(&ir, &mut with_counts);
                    let b = radiance(&without, &mut without_counts);
                    assert_eq!(
                        a.to_array().map(f32::to_bits),
                        b.to_array().map(f32::to_bits)
                    );
                }
            }
        }
        let left_out = with_counts.residual_skipped;
        assert!(
            left_out * 5 > without_counts.residual,
            "{left_out} of {without_counts:?}"
        );
        assert_eq!(without_counts.residual_skipped, 0);
        assert_eq!(with_counts.residual + left_out, without_counts.residual);
        assert_eq!(with_counts.closest + left_out, without_counts.closest);
        assert_eq!(with_counts.shadow, without_counts.shadow);
    }

    #[test]
    fn a_pass_without_uniform_views_gathers_the_same_light_by_the_general_path() {
        // The views are a cache: without them every VPL goes through `unoccluded_contribution`
        // one lane at a time, whose G rounds differently (a few ulps), nothing else.
        let (scene, ir) = cornell(Bounding::Compensated, None);
        let sampler = Sampler::new(crate::sampling::SamplerKind::Sobol, 3, (8, 8));
        let camera = Camera::new(scene.camera(), 8, 8).unwrap();
        let with_views = ir.prepare_pass(&scene, &sampler, &camera, 0);
        let mut without = ir.prepare_pass(&scene, &sampler, &camera, 0);
        without.uniform.clear();
        let mut compared = 0;
        for i in 0..64u32 {
            let (x, y) = (i % 8, i / 8);
            let ray = camera.generate_ray(glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            let subset = (i % 8) as usize;
            let radiance = |pass: &VplPass| {
                let mut stream = sampler.pixel_sample(x, y, 0);
                ir.radiance(
                    &scene,
                    pass,
                    subset,
                    ray,
                    &mut stream,
                    &mut RayCounts::default(),
                )
            };
            let (a, b) = (radiance(&with_views), radiance(&without));
            assert!(
                (a - b).abs().max_element() <= 1e-4 * a.max_element(),
                "pixel ({x}, {y}): {a} with the views, {b} without"
            );
            compared += (a.max_element() > 0.0) as u32;
        }
        assert!(compared > 50, "{compared} lit pixels");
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
                // The general (non-diffuse) receiver path.
                let receiver = Receiver {
                    diffuse: None,
                    ..Receiver::new(&vertex(y, *bsdf, wo), &ir.split)
                };
                let c = ir.unoccluded_contribution(&scene, &vpl, &receiver);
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
