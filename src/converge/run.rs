//! One progressive run per method, with error snapshots at doubling run times.
//!
//! A method renders progressively (no planned sample count, like `radiant render --time`) until
//! its render time reaches the budget B. After every batch of passes the render loop shows the
//! film to [`SnapshotObserver`]; when the render time first reaches the next checkpoint
//! B/2^(n−1), …, B/4, B/2, B, the film's mean is compared with the reference (or its variance
//! estimated) and recorded with the measured render time, not the nominal one: a batch ends a
//! little after the checkpoint it crosses.
//!
//! Time: wall-clock of the render loop, which starts after the scene is loaded and built and the
//! threads started, minus the time spent evaluating earlier snapshots (measured around each
//! evaluation and subtracted), so the curves are those of an uninstrumented render.
//!
//! Rays per snapshot: the loop reports rays only at the end; a snapshot's count is the final
//! count scaled by its share of the passes (every pass traces the same expected number of rays).

use super::mask::EmitterMask;
use super::metrics::{compare, estimate_from_film, ErrorMetrics};
use crate::error::{Error, Result};
use crate::film::{Film, Image};
use crate::integrator::IntegratorKind;
use crate::render::{render, Progress, RenderObserver, RenderSettings};
use crate::sampling::SamplerKind;
use crate::scene::Scene;
use std::time::{Duration, Instant};

/// An estimator and its point set: `integrator:sampler` on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Method {
    /// Integrator.
    pub integrator: IntegratorKind,
    /// Sampler.
    pub sampler: SamplerKind,
}

impl Method {
    /// Parses `integrator:sampler`, names as [`IntegratorKind::from_name`] and
    /// [`SamplerKind::from_name`] know them.
    ///
    /// # Errors
    /// No colon, or an unknown name (the message lists the known ones).
    pub fn parse(spec: &str) -> Result<Method> {
        let (i, s) = spec.split_once(':').ok_or_else(|| {
            Error::Settings(format!(
                "method \"{spec}\": expected INTEGRATOR:SAMPLER, e.g. path:sobol"
            ))
        })?;
        let names = |all: Vec<&str>| all.join(", ");
        let integrator = IntegratorKind::from_name(i.trim()).ok_or_else(|| {
            Error::Settings(format!(
                "method \"{spec}\": unknown integrator \"{i}\"; expected one of: {}",
                names(IntegratorKind::ALL.iter().map(|k| k.name()).collect())
            ))
        })?;
        let sampler = SamplerKind::from_name(s.trim()).ok_or_else(|| {
            Error::Settings(format!(
                "method \"{spec}\": unknown sampler \"{s}\"; expected one of: {}",
                names(SamplerKind::ALL.iter().map(|k| k.name()).collect())
            ))
        })?;
        Ok(Method {
            integrator,
            sampler,
        })
    }

    /// `integrator:sampler`.
    pub fn label(&self) -> String {
        format!("{}:{}", self.integrator.name(), self.sampler.name())
    }
}

/// How the runs are made.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvergeSettings {
    /// Render time per method.
    pub budget: Duration,
    /// Number of checkpoints: at B/2^(n−1), …, B/2, B.
    pub checkpoints: u32,
    /// Film size.
    pub resolution: (u32, u32),
    /// Seed of every run.
    pub seed: u64,
    /// Worker threads (None: one per core).
    pub threads: Option<usize>,
}

/// Checkpoint times B/2^(n−1), …, B/2, B in seconds (empty for n = 0).
pub fn checkpoint_times(budget: f64, count: u32) -> Vec<f64> {
    (0..count)
        .map(|i| budget / 2f64.powi((count - 1 - i) as i32))
        .collect()
}

/// The state of one run at one checkpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snapshot {
    /// Render seconds so far (evaluation time excluded).
    pub seconds: f64,
    /// Passes (samples per pixel) so far.
    pub passes: u64,
    /// Rays so far (the final count scaled by the share of passes).
    pub rays: u64,
    /// The errors of the film's mean at this point.
    pub metrics: ErrorMetrics,
}

/// One method's run.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// What was run.
    pub method: Method,
    /// Snapshots in increasing time.
    pub snapshots: Vec<Snapshot>,
    /// Render seconds of the whole run (evaluation time excluded).
    pub seconds: f64,
    /// Seconds spent evaluating snapshots (excluded above).
    pub evaluation_seconds: f64,
    /// Passes of the whole run.
    pub passes: u64,
    /// Rays of the whole run.
    pub rays: u64,
    /// Samples the render loop counted as NaN, Inf or negative.
    pub invalid_samples: u64,
    /// Threads used.
    pub threads: usize,
    /// Pass values counted as fireflies over the run ([`crate::render::RenderStats::fireflies`]).
    pub fireflies: u64,
    /// The final image (the film's mean).
    pub image: crate::film::Image,
    /// The largest per-channel |mean(image) − mean(reference)| / s.e.(mean(image)) of the final
    /// image (the s.e. from the spread of the pass means); `None` without a reference.
    pub mean_z: Option<f64>,
}

/// Which error a curve shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// RMSE over all channel values.
    Rmse,
    /// RMSE over the pixels outside the emitter mask.
    RmseNoEmitter,
    /// Relative MSE.
    RelMse,
}

impl Metric {
    /// Every metric, in report order.
    pub const ALL: [Metric; 3] = [Metric::Rmse, Metric::RmseNoEmitter, Metric::RelMse];

    /// Column name (also the plot's file stem).
    pub fn name(self) -> &'static str {
        match self {
            Metric::Rmse => "rmse",
            Metric::RmseNoEmitter => "rmse_no_emitter",
            Metric::RelMse => "rel_mse",
        }
    }

    /// Human-readable title.
    pub fn title(self) -> &'static str {
        match self {
            Metric::Rmse => "RMSE (all pixels)",
            Metric::RmseNoEmitter => "RMSE (pixels not seeing an emitter)",
            Metric::RelMse => "relMSE = mean((img-ref)^2 / (ref^2 + 0.01))",
        }
    }

    /// The value in `m`.
    pub fn of(self, m: &ErrorMetrics) -> f64 {
        match self {
            Metric::Rmse => m.rmse,
            Metric::RmseNoEmitter => m.rmse_no_emitter,
            Metric::RelMse => m.rel_mse,
        }
    }
}

impl Curve {
    /// (seconds, error) of every snapshot for `metric`.
    pub fn points(&self, metric: Metric) -> Vec<(f64, f64)> {
        self.snapshots
            .iter()
            .map(|s| (s.seconds, metric.of(&s.metrics)))
            .collect()
    }

    /// True when a snapshot held NaN/Inf or the render loop counted invalid samples.
    pub fn failed(&self) -> bool {
        self.invalid_samples > 0 || self.snapshots.iter().any(|s| s.metrics.is_failure())
    }
}

/// What a snapshot is compared with.
#[derive(Clone, Copy)]
pub enum Target<'a> {
    /// A reference image.
    Reference(&'a Image),
    /// No reference: the film's own variance over passes.
    PassVariance,
}

/// Takes snapshots at checkpoint times during a render and stops it at the budget; forwards
/// `started`, `progress` and `cancelled` to an inner observer (a progress display).
pub struct SnapshotObserver<'a> {
    inner: &'a mut dyn RenderObserver,
    target: Target<'a>,
    mask: &'a EmitterMask,
    checkpoints: Vec<f64>,
    next: usize,
    evaluation: Duration,
    snapshots: Vec<Snapshot>,
}

impl<'a> SnapshotObserver<'a> {
    /// An observer taking snapshots at `checkpoints` (seconds of render time, increasing); the
    /// render is cancelled after the last one.
    pub fn new(
        inner: &'a mut dyn RenderObserver,
        target: Target<'a>,
        mask: &'a EmitterMask,
        checkpoints: Vec<f64>,
    ) -> Self {
        SnapshotObserver {
            inner,
            target,
            mask,
            checkpoints,
            next: 0,
            evaluation: Duration::ZERO,
            snapshots: Vec::new(),
        }
    }

    /// The snapshots taken, and the total time spent taking them.
    pub fn into_snapshots(self) -> (Vec<Snapshot>, Duration) {
        (self.snapshots, self.evaluation)
    }

    fn evaluate(&self, film: &Film) -> Result<ErrorMetrics> {
        match self.target {
            Target::Reference(reference) => compare(&film.mean(), reference, self.mask),
            Target::PassVariance => estimate_from_film(film, self.mask),
        }
    }
}

impl RenderObserver for SnapshotObserver<'_> {
    fn started(&mut self, plan: &str) {
        self.inner.started(plan);
    }

    fn progress(&mut self, progress: &Progress) {
        self.inner.progress(progress);
    }

    fn batch_done(&mut self, film: &Film, progress: &Progress) -> Result<()> {
        self.inner.batch_done(film, progress)?;
        let render_time = progress
            .elapsed
            .saturating_sub(self.evaluation)
            .as_secs_f64();
        if self.next >= self.checkpoints.len() || render_time < self.checkpoints[self.next] {
            return Ok(());
        }
        let t0 = Instant::now();
        let metrics = self.evaluate(film)?;
        self.snapshots.push(Snapshot {
            seconds: render_time,
            passes: progress.passes,
            rays: 0,
            metrics,
        });
        // One batch may cross several early checkpoints; it counts once.
        while self.next < self.checkpoints.len() && render_time >= self.checkpoints[self.next] {
            self.next += 1;
        }
        self.evaluation += t0.elapsed();
        Ok(())
    }

    fn cancelled(&self) -> bool {
        self.next >= self.checkpoints.len() || self.inner.cancelled()
    }
}

/// Renders `method` on `scene` for the budget, taking snapshots; `display` sees the render's
/// progress.
///
/// # Errors
/// Invalid settings, a reference or mask of the wrong size, or a reference holding NaN/Inf.
/// NaN/Inf in a snapshot is not an error here: it is recorded (see [`Curve::failed`]).
pub fn run_method(
    scene: &Scene,
    method: Method,
    settings: &ConvergeSettings,
    target: Target<'_>,
    mask: &EmitterMask,
    display: &mut dyn RenderObserver,
) -> Result<Curve> {
    let budget = settings.budget.as_secs_f64();
    if !(budget > 0.0 && budget.is_finite()) || settings.checkpoints == 0 {
        return Err(Error::Settings(
            "the budget must be positive and there must be at least one checkpoint".into(),
        ));
    }
    if mask.resolution() != settings.resolution {
        return Err(Error::Settings(
            "emitter mask and film differ in size".into(),
        ));
    }
    let render_settings = RenderSettings {
        integrator: method.integrator,
        sampler: method.sampler,
        seed: settings.seed,
        spp: None,
        // The observer stops the run; this limit is only a backstop (evaluation time counts
        // against it, so it is generous).
        time_limit: Some(settings.budget * 4 + Duration::from_secs(60)),
        resolution: Some(settings.resolution),
        threads: settings.threads,
        max_depth: None,
        ir: Default::default(),
        resume: None,
        pass_range: None,
    };
    let checkpoints = checkpoint_times(budget, settings.checkpoints);
    let mut observer = SnapshotObserver::new(display, target, mask, checkpoints);
    let out = render(scene, &render_settings, &mut observer)?;
    let (mut snapshots, evaluation) = observer.into_snapshots();
    let image = out.film.mean();
    let total_rays = out.stats.rays.total();
    let passes = out.stats.passes.max(1);
    for s in &mut snapshots {
        s.rays = ((total_rays as u128 * s.passes as u128) / passes as u128) as u64;
    }
    Ok(Curve {
        method,
        snapshots,
        seconds: (out.stats.seconds - evaluation.as_secs_f64()).max(0.0),
        evaluation_seconds: evaluation.as_secs_f64(),
        passes: out.stats.passes,
        rays: total_rays,
        invalid_samples: out.stats.rays.invalid_samples,
        threads: out.stats.threads,
        fireflies: out.stats.fireflies,
        mean_z: match target {
            Target::Reference(r) => {
                let se = out.film.variance_of_image_mean().map(f64::sqrt);
                Some(((image.mean() - r.mean()).abs() / se).max_element())
            }
            Target::PassVariance => None,
        },
        image,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Silent;

    #[test]
    fn methods_parse_by_name_and_errors_list_the_choices() {
        let m = Method::parse("path:sobol").unwrap();
        assert_eq!(m.integrator, IntegratorKind::Path);
        assert_eq!(m.sampler, SamplerKind::Sobol);
        assert_eq!(m.label(), "path:sobol");
        let e = Method::parse("path").unwrap_err().to_string();
        assert!(e.contains("INTEGRATOR:SAMPLER"), "{e}");
        let e = Method::parse("nope:sobol").unwrap_err().to_string();
        assert!(e.contains("path"), "{e}");
        let e = Method::parse("path:nope").unwrap_err().to_string();
        assert!(e.contains("sobol"), "{e}");
    }

    #[test]
    fn checkpoints_double_up_to_the_budget() {
        assert_eq!(checkpoint_times(8.0, 4), vec![1.0, 2.0, 4.0, 8.0]);
        assert!(checkpoint_times(8.0, 0).is_empty());
    }

    #[test]
    fn a_run_snapshots_in_increasing_time_and_stops_after_the_budget() {
        let scene = Scene::embedded("cornell-box").unwrap();
        let settings = ConvergeSettings {
            budget: Duration::from_millis(400),
            checkpoints: 3,
            resolution: (16, 16),
            seed: 1,
            threads: Some(2),
        };
        let mask = EmitterMask::from_camera(&scene, settings.resolution).unwrap();
        let method = Method::parse("path:random").unwrap();
        let curve = run_method(
            &scene,
            method,
            &settings,
            Target::PassVariance,
            &mask,
            &mut Silent,
        )
        .unwrap();
        assert!(!curve.snapshots.is_empty() && curve.snapshots.len() <= 3);
        let last = curve.snapshots.last().unwrap();
        assert!(last.seconds >= 0.4, "{}", last.seconds);
        assert_eq!(last.passes, curve.passes);
        assert_eq!(last.rays, curve.rays);
        for w in curve.snapshots.windows(2) {
            assert!(w[0].seconds < w[1].seconds && w[0].passes < w[1].passes);
            assert!(w[0].rays <= w[1].rays);
        }
        assert!(!curve.failed());
        assert!(last.metrics.rmse > 0.0 && last.metrics.rmse.is_finite());
    }
}
