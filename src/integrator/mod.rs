//! Integrators: the estimators of the pixel radiance, behind one per-sample interface.
//!
//! The render loop ([`crate::render`]) owns passes, threads and the film; an integrator supplies only
//! the estimate of one pixel sample of one pass. Pass-level preparation (for instant radiosity: the
//! VPL set of the pass) is shared by all pixels of that pass.

mod gather;
pub mod instant_radiosity;
mod path;
mod residual_reach;

pub use instant_radiosity::{Bounding, InstantRadiosity, LANES};
pub use path::{power_heuristic, PathTracer};

use crate::camera::Camera;
use crate::error::Result;
use crate::geometry::Ray;
use crate::sampling::{SampleStream, Sampler};
use crate::scene::{Scene, SurfaceHit};
use crate::vpl::VplPass;
use glam::Vec3;

/// Which estimator renders the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum IntegratorKind {
    /// Instant radiosity, G bounded by b and the clamped-away part added back by residual rays:
    /// unbiased, and the default.
    #[default]
    Ir,
    /// Instant radiosity, G bounded only: the talk's "biased result of only bounding".
    IrClamped,
    /// Instant radiosity with the raw geometric term.
    IrUnbounded,
    /// Unbiased path tracing with next-event estimation and MIS: the reference.
    Path,
}

impl IntegratorKind {
    /// Every kind.
    pub const ALL: &'static [IntegratorKind] = &[
        IntegratorKind::Ir,
        IntegratorKind::IrClamped,
        IntegratorKind::IrUnbounded,
        IntegratorKind::Path,
    ];

    /// Name on the command line, in scene files and in image headers.
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Ir => "ir",
            IntegratorKind::IrClamped => "ir-clamped",
            IntegratorKind::IrUnbounded => "ir-unbounded",
            IntegratorKind::Path => "path",
        }
    }

    /// The kind called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|k| k.name() == name)
    }
}

/// Rays traced, by purpose, for the closing summary and the benchmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Camera rays and their continuations (closest-hit queries).
    pub closest: u64,
    /// Shadow rays (occlusion queries).
    pub shadow: u64,
    /// Residual (compensation) rays, counted in `closest` too.
    pub residual: u64,
    /// Residual rays left out because nothing lay within their range (not traced, not counted
    /// above).
    pub residual_skipped: u64,
    /// Paths cut by the safety cap on path length (should stay 0; reported, never hidden).
    pub capped_paths: u64,
    /// Samples that were NaN, infinite or negative (kept in the film, so they show; must stay 0).
    pub invalid_samples: u64,
}

impl RayCounts {
    /// Sum of two counts.
    pub fn add(&mut self, o: &RayCounts) {
        self.closest += o.closest;
        self.shadow += o.shadow;
        self.residual += o.residual;
        self.residual_skipped += o.residual_skipped;
        self.capped_paths += o.capped_paths;
        self.invalid_samples += o.invalid_samples;
    }

    /// All queries.
    pub fn total(&self) -> u64 {
        self.closest + self.shadow
    }
}

/// True when a contribution is worth its shadow ray: some channel positive, or not finite (a
/// non-finite value is a bug below; it is kept so that the render loop counts it, never dropped).
#[inline]
pub(crate) fn contributes(v: Vec3) -> bool {
    !v.is_finite() || v.max_element() > 0.0
}

/// What an integrator prepares once per pass and shares among all pixels of that pass (for
/// instant radiosity: the pass's VPL set). A pass is defined by its index alone, so this depends
/// only on (scene, sampler, pass index).
#[derive(Debug, Default)]
pub enum PassData {
    /// Nothing is shared (path tracing).
    #[default]
    None,
    /// The pass's VPL set and caustic splats (instant radiosity).
    Vpl(VplPass),
}

impl PassData {
    /// Radiance this pass adds to the pixels of row `y` on top of their own estimates
    /// (light-tracing splats), as (row-major pixel index, value) in pixel order.
    pub fn splats(&self, y: u32) -> &[(u32, Vec3)] {
        match self {
            PassData::Vpl(VplPass {
                caustics: Some(c), ..
            }) => c.row(y),
            _ => &[],
        }
    }

    /// Rays spent preparing the pass.
    pub fn rays(&self) -> RayCounts {
        match self {
            PassData::None => RayCounts::default(),
            PassData::Vpl(v) => v.rays,
        }
    }
}

/// Parameters of the instant radiosity family (ignored by the path tracer).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IrSettings {
    /// The bound b (None: automatic, scale-invariant).
    pub bound: Option<f32>,
    /// Light paths per pass.
    pub vpl_paths: Option<u32>,
    /// Camera samples per pixel per pass (= interleaved VPL subsets).
    pub samples_per_pass: Option<u32>,
    /// Emitter VPLs (direct light) per pass (None: one per camera sample of the pass).
    pub direct_vpls: Option<u32>,
    /// Caustic light paths per pass, per pixel of the film.
    pub caustic_paths_per_pixel: Option<f32>,
    /// How caustics are estimated (None: MIS of light tracing and camera gathering).
    pub caustics: Option<crate::vpl::CausticStrategy>,
    /// Phong exponent from which a lobe is a chain lobe (sampled, never connected).
    pub near_specular: Option<f32>,
    /// Shadow-ray culling threshold, relative to each receiver's unoccluded VPL sum (0: off).
    pub shadow_cull: Option<f32>,
}

/// A configured integrator.
#[derive(Clone, Debug)]
pub enum Integrator {
    /// See [`PathTracer`].
    Path(PathTracer),
    /// See [`InstantRadiosity`].
    Ir(IntegratorKind, InstantRadiosity),
}

impl Integrator {
    /// The integrator of `kind` for `scene`.
    ///
    /// # Errors
    /// Invalid instant-radiosity parameters.
    pub fn new(
        kind: IntegratorKind,
        max_depth: Option<u32>,
        ir: &IrSettings,
        scene: &Scene,
        resolution: (u32, u32),
    ) -> Result<Self> {
        let bounding = match kind {
            IntegratorKind::Path => return Ok(Integrator::Path(PathTracer::new(max_depth))),
            IntegratorKind::Ir => Bounding::Compensated,
            IntegratorKind::IrClamped => Bounding::Clamped,
            IntegratorKind::IrUnbounded => Bounding::Unbounded,
        };
        Ok(Integrator::Ir(
            kind,
            InstantRadiosity::new(bounding, ir, scene, resolution)?,
        ))
    }

    /// Its kind.
    pub fn kind(&self) -> IntegratorKind {
        match self {
            Integrator::Path(_) => IntegratorKind::Path,
            Integrator::Ir(kind, _) => *kind,
        }
    }

    /// Camera samples each pixel takes per pass.
    pub fn samples_per_pass(&self) -> u32 {
        match self {
            Integrator::Path(_) => 1,
            Integrator::Ir(_, ir) => ir.samples_per_pass(),
        }
    }

    /// Light paths and emitter VPLs of a pass's VPL set (0, 0 for the path tracer).
    pub fn vpl_set_size(&self) -> (u32, u32) {
        match self {
            Integrator::Path(_) => (0, 0),
            Integrator::Ir(_, ir) => ir.vpl_set_size(),
        }
    }

    /// Caustic light paths traced per pass (0 for the path tracer and scenes without chain lobes).
    pub fn caustic_paths_per_pass(&self) -> u32 {
        match self {
            Integrator::Path(_) => 0,
            Integrator::Ir(_, ir) => ir.caustic_paths(),
        }
    }

    /// A line describing what the integrator will do on `scene` (printed in the summary).
    pub fn plan(&self, scene: &Scene) -> String {
        match self {
            Integrator::Path(p) => p.plan(scene),
            Integrator::Ir(_, ir) => ir.plan(scene),
        }
    }

    /// The data of pass `pass`, shared by all its pixels.
    pub fn prepare_pass(
        &self,
        scene: &Scene,
        sampler: &Sampler,
        camera: &Camera,
        pass: u64,
    ) -> PassData {
        match self {
            Integrator::Path(_) => PassData::None,
            Integrator::Ir(_, ir) => PassData::Vpl(ir.prepare_pass(scene, sampler, camera, pass)),
        }
    }

    /// Radiance estimate along camera ray `ray` for camera sample `sample` (of
    /// [`Self::samples_per_pass`]) of the pass whose data is `pass`.
    #[inline(always)]
    pub fn radiance(
        &self,
        scene: &Scene,
        pass: &PassData,
        sample: u32,
        ray: Ray,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> Vec3 {
        match (self, pass) {
            (Integrator::Path(p), _) => p.radiance(scene, ray, stream, counts),
            (Integrator::Ir(_, ir), PassData::Vpl(v)) => {
                ir.radiance(scene, v, sample as usize, ray, stream, counts)
            }
            (Integrator::Ir(..), PassData::None) => Vec3::ZERO,
        }
    }

    /// Radiance estimates along up to [`LANES`] camera rays of camera sample `sample`, one per
    /// stream: `out[i]` for `rays[i]`, whose residual rays are added to `residual[i]`. Instant
    /// radiosity traces them as one wavefront (a shared VPL gather), from `camera_hits` where
    /// the caller traced the rays already; the path tracer one by one, tracing them itself (the
    /// render loop gives it whole rows instead, [`PathTracer::radiance_wavefront`]).
    /// Either way each value is bitwise what [`Integrator::radiance`] gives it alone where
    /// Embree's packets give the same hits (all but exact ties between overlapping triangles,
    /// `embree::Coherence`).
    ///
    /// Always inlined, as is the path tracer below it: the render loop runs in AVX2 code, and each
    /// out-of-line baseline x86-64 layer between it and the integrator's own AVX2 code costs a
    /// call and a `vzeroupper` per path.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn radiance_octet(
        &self,
        scene: &Scene,
        pass: &PassData,
        sample: u32,
        (rays, camera_hits): (&[Ray], Option<&[Option<SurfaceHit>]>),
        streams: &mut [SampleStream],
        counts: &mut RayCounts,
        out: &mut [Vec3],
        residual: &mut [u64],
    ) {
        match (self, pass) {
            (Integrator::Ir(_, ir), PassData::Vpl(v)) => ir.radiance_octet(
                scene,
                v,
                sample as usize,
                (rays, camera_hits),
                streams,
                counts,
                out,
                residual,
            ),
            _ => {
                debug_assert!(camera_hits.is_none(), "the path tracer traces its own rays");
                for (((ray, stream), o), r) in rays
                    .iter()
                    .zip(streams.iter_mut())
                    .zip(out.iter_mut())
                    .zip(residual.iter_mut())
                {
                    let before = counts.residual;
                    *o = self.radiance(scene, pass, sample, *ray, stream, counts);
                    *r += counts.residual - before;
                }
            }
        }
    }
}
