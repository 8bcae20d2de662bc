//! Integrators: the estimators of the pixel radiance, behind one per-sample interface.
//!
//! The render loop ([`crate::render`]) owns passes, threads and the film; an integrator supplies only
//! the estimate of one pixel sample of one pass. Pass-level preparation (for instant radiosity: the
//! VPL set of the pass) is shared by all pixels of that pass.

mod path;

pub use path::PathTracer;

use crate::camera::Camera;
use crate::geometry::Ray;
use crate::sampling::{SampleStream, Sampler};
use crate::scene::Scene;
use glam::Vec3;

/// Which estimator renders the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum IntegratorKind {
    /// Unbiased path tracing with next-event estimation and MIS: the reference.
    #[default]
    Path,
}

impl IntegratorKind {
    /// Every kind.
    pub const ALL: &'static [IntegratorKind] = &[IntegratorKind::Path];

    /// Name on the command line, in scene files and in image headers.
    pub fn name(self) -> &'static str {
        match self {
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
        self.capped_paths += o.capped_paths;
        self.invalid_samples += o.invalid_samples;
    }

    /// All queries.
    pub fn total(&self) -> u64 {
        self.closest + self.shadow
    }
}

/// What an integrator prepares once per pass and shares among all pixels of that pass (for
/// instant radiosity: the pass's VPL set). A pass is defined by its index alone, so this depends
/// only on (scene, sampler, pass index).
#[derive(Debug, Default)]
pub enum PassData {
    /// Nothing is shared (path tracing).
    #[default]
    None,
}

impl PassData {
    /// Per-pixel radiance this pass adds on top of the per-pixel estimates (light-tracing
    /// splats), row-major; `None` when the integrator splats nothing.
    pub fn splat(&self) -> Option<&[Vec3]> {
        match self {
            PassData::None => None,
        }
    }

    /// Rays spent preparing the pass.
    pub fn rays(&self) -> RayCounts {
        RayCounts::default()
    }
}

/// A configured integrator.
#[derive(Clone, Debug)]
pub enum Integrator {
    /// See [`PathTracer`].
    Path(PathTracer),
}

impl Integrator {
    /// The integrator of `kind` with its default parameters and an optional cap on path depth.
    pub fn new(kind: IntegratorKind, max_depth: Option<u32>) -> Self {
        match kind {
            IntegratorKind::Path => Integrator::Path(PathTracer::new(max_depth)),
        }
    }

    /// Its kind.
    pub fn kind(&self) -> IntegratorKind {
        match self {
            Integrator::Path(_) => IntegratorKind::Path,
        }
    }

    /// A line describing what the integrator will do on `scene` (printed in the summary).
    pub fn plan(&self, scene: &Scene) -> String {
        match self {
            Integrator::Path(p) => p.plan(scene),
        }
    }

    /// The data of pass `pass`, shared by all its pixels.
    pub fn prepare_pass(
        &self,
        _scene: &Scene,
        _sampler: &Sampler,
        _camera: &Camera,
        _pass: u64,
    ) -> PassData {
        match self {
            Integrator::Path(_) => PassData::None,
        }
    }

    /// Radiance estimate along camera ray `ray` for one pixel sample of the pass `pass`.
    pub fn radiance(
        &self,
        scene: &Scene,
        _pass: &PassData,
        ray: Ray,
        stream: &mut SampleStream,
        counts: &mut RayCounts,
    ) -> Vec3 {
        match self {
            Integrator::Path(p) => p.radiance(scene, ray, stream, counts),
        }
    }
}
