//! The render loop: passes over the film, in parallel, deterministic for any thread count.
//!
//! Pass `k` gives every pixel one sample, pixel (x, y)'s sample number `k`; a pass is defined by its
//! index alone. Passes run in batches: within a batch, rayon hands out film rows, and each row's
//! task renders its pixels for every pass of the batch in pass order, adding into the pixel's own
//! sums. No sum is ever touched by two threads, and the order of additions is the pass order, so the
//! image is bitwise identical for 1 or N threads and for any batching.
//!
//! Stopping: after a fixed number of passes (`spp`), or when the time budget would be exceeded by
//! the next batch (`time_limit`), or when the observer asks to cancel (checked between batches,
//! which are sized to last about a quarter of a second).
//!
//! Resuming: `resume` is a film saved after `K` passes (see [`crate::film::Checkpoint`]); the loop
//! starts at pass `K` and adds passes in the same order, so the result is bitwise the one an
//! uninterrupted run gives. [`checkpoint_settings`] lists what must match for that to hold. A
//! resumed time-limited render gets its time budget afresh.
//!
//! Pass ranges: `pass_range` renders exactly passes `A .. B−1` of the render's sequences (a part
//! of a split render, [`crate::film::merge_parts`]); `A` must be a multiple of
//! [`crate::film::PASS_BLOCK`]. Batches never cross a block boundary, so the film's reduction
//! order is that of the pass indices alone (see [`crate::film`]).
//!
//! Memory: before the film is allocated, [`crate::limits::check_render_memory`] refuses renders
//! whose film, output and per-pass data would not fit (a resumed film is already allocated).

use crate::camera::Camera;
use crate::embree::{Coherence, Packet16};
use crate::error::{Error, Result};
use crate::film::{Film, ImageMetadata};
use crate::geometry::Ray;
use crate::integrator::{Integrator, IntegratorKind, IrSettings, PassData, RayCounts, LANES};
use crate::sampling::{dimensions as dim, SampleStream, Sampler, SamplerKind};
use crate::scene::Scene;
use crate::simd;
use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;
use std::time::{Duration, Instant};

mod fireflies;
pub use fireflies::{luminance, FIREFLY_STOPS};

/// Everything that configures a render beyond the scene.
///
/// # Parameters
/// | field         | meaning                                                          | default            |
/// |---------------|------------------------------------------------------------------|--------------------|
/// | `integrator`  | estimator                                                        | `path`             |
/// | `sampler`     | point set feeding every random decision                          | `sobol`            |
/// | `seed`        | scrambling seed                                                  | 0                  |
/// | `spp`         | passes (= samples per pixel); `None` with no time limit: scene's | scene's, else 64   |
/// | `time_limit`  | stop before this wall-clock budget is exceeded                   | none               |
/// | `resolution`  | film size override                                               | scene's            |
/// | `threads`     | worker threads                                                   | all cores          |
/// | `max_depth`   | cap on path vertices (biased, for debugging)                     | none (roulette)    |
/// | `resume`      | film to continue from (a checkpoint's), starting at its pass count | none (empty film) |
/// | `pass_range`  | render exactly passes `A..B` (`spp`: the whole render's total, optional) | all passes |
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderSettings {
    /// Estimator.
    pub integrator: IntegratorKind,
    /// Sampler kind.
    pub sampler: SamplerKind,
    /// Seed.
    pub seed: u64,
    /// Passes to render.
    pub spp: Option<u32>,
    /// Wall-clock budget.
    pub time_limit: Option<Duration>,
    /// Film size override.
    pub resolution: Option<(u32, u32)>,
    /// Worker threads (None: one per core).
    pub threads: Option<usize>,
    /// Optional cap on path vertices.
    pub max_depth: Option<u32>,
    /// Instant radiosity parameters.
    pub ir: IrSettings,
    /// Starting state: the film of an interrupted render with the same settings.
    pub resume: Option<Film>,
    /// Render only passes `start .. end` (start a multiple of [`crate::film::PASS_BLOCK`]); `spp`
    /// is then the total of the whole render (needed by stratifying samplers), or `None`.
    pub pass_range: Option<std::ops::Range<u64>>,
}

/// Most passes the render loop prepares and renders in one batch.
pub const MAX_BATCH_PASSES: u64 = 1024;

/// What identifies a render for resuming, as `(key, value)` text: everything that decides the
/// value of pass `k` (radiant's version, the scene's name, file and geometry, integrator, sampler,
/// seed, resolution, planned passes — stratifying samplers depend on them — and the depth cap).
pub fn checkpoint_settings(scene: &Scene, settings: &RenderSettings) -> Vec<(String, String)> {
    let (width, height) = settings.resolution.unwrap_or(scene.resolution());
    let source = std::fs::canonicalize(scene.source()).unwrap_or(scene.source().to_path_buf());
    let mesh = scene.mesh();
    let mut bytes = Vec::with_capacity(mesh.positions.len() * 12 + mesh.triangles.len() * 16);
    for p in &mesh.positions {
        p.to_array()
            .iter()
            .for_each(|c| bytes.extend_from_slice(&c.to_bits().to_le_bytes()));
    }
    for (t, m) in mesh.triangles.iter().zip(&mesh.material) {
        t.iter()
            .chain(std::iter::once(m))
            .for_each(|i| bytes.extend_from_slice(&i.to_le_bytes()));
    }
    let spp = match (&settings.pass_range, planned_passes(scene, settings)) {
        (Some(_), _) => settings
            .spp
            .map_or("unspecified".to_string(), |n| n.to_string()),
        (None, Some(n)) => n.to_string(),
        (None, None) => "time-limited".to_string(),
    };
    // Materials, lights and camera as text (Rust's float formatting round-trips exactly).
    let content = format!(
        "{:?}{:?}{:?}",
        scene.camera(),
        scene.materials(),
        scene.lights()
    );
    [
        ("radiant", env!("CARGO_PKG_VERSION").to_string()),
        ("scene", scene.name().to_string()),
        ("scene file", source.display().to_string()),
        (
            "geometry",
            format!(
                "{} triangles, fingerprint {:016x}",
                mesh.triangles.len(),
                crate::film::checkpoint_fingerprint(&bytes)
            ),
        ),
        (
            "scene content",
            format!(
                "fingerprint {:016x}",
                crate::film::checkpoint_fingerprint(content.as_bytes())
            ),
        ),
        ("textures", {
            // The texels themselves: the materials above name textures only by index.
            let mut state = crate::film::checkpoint_fingerprint(&[]);
            for t in scene.textures() {
                t.for_each_content_chunk(|b| {
                    state = crate::film::checkpoint_fingerprint_more(state, b)
                });
            }
            format!("{}, fingerprint {state:016x}", scene.textures().len())
        }),
        ("integrator", settings.integrator.name().to_string()),
        ("ir", format!("{:?}", ir_settings(settings))),
        ("samples per pass", samples_per_pass(settings).to_string()),
        ("sampler", settings.sampler.name().to_string()),
        ("seed", settings.seed.to_string()),
        ("resolution", format!("{width}x{height}")),
        ("spp", spp),
        (
            "max depth",
            settings
                .max_depth
                .map_or("none".to_string(), |d| d.to_string()),
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// Camera samples each pixel takes per pass under `settings` (1 for the path tracer).
pub fn samples_per_pass(settings: &RenderSettings) -> u32 {
    use crate::integrator::instant_radiosity::DEFAULT_SUBSETS;
    let ir = ir_settings(settings);
    match settings.integrator {
        crate::integrator::IntegratorKind::Path => 1,
        _ => ir.samples_per_pass.unwrap_or(
            ir.vpl_paths
                .map_or(DEFAULT_SUBSETS, |n| DEFAULT_SUBSETS.min(n.max(1))),
        ),
    }
}

/// Camera samples per pixel of a pass in a render bounded by time alone (its light paths and
/// emitter VPLs follow per sample, `InstantRadiosity::new`).
pub const TIME_LIMITED_SAMPLES_PER_PASS: u32 = 1;

/// The instant-radiosity settings a render uses: `settings.ir`, except that a render bounded by
/// time alone (no pass count, no pass range) whose pass size was left to the defaults takes
/// passes an eighth the default size, [`TIME_LIMITED_SAMPLES_PER_PASS`]: the same light paths
/// and emitter VPLs per camera sample, so the same estimator per sample, in units small
/// enough that a short budget is not lost to a pass that does not fit. Measured
/// (docs/performance.md): quarter-size passes (2 samples of 48 paths) against the default ones
/// at 1 s, Mitsuba 3 in the same run, with 4 paths per sample then: the default passes fitted
/// once, in 0.53 s, for a non-emitter RMSE of 0.75× Mitsuba's; the small ones five times in
/// 0.86 s, 0.65×; at 8 s both gave 0.69–0.70×.
/// Eighth-size against quarter-size (eleventh round, Cornell box 256²): MSE × s 0.95 at equal
/// passes; at `--time 1`, 11–12 spp in 0.92–0.99 s against 6–12 spp in 0.81–0.97 s.
pub fn ir_settings(settings: &RenderSettings) -> IrSettings {
    let mut ir = settings.ir.clone();
    let time_alone =
        settings.time_limit.is_some() && settings.spp.is_none() && settings.pass_range.is_none();
    if time_alone && ir.samples_per_pass.is_none() && ir.vpl_paths.is_none() {
        ir.samples_per_pass = Some(TIME_LIMITED_SAMPLES_PER_PASS);
    }
    ir
}

/// Passes a render plans: `spp`, else none when time-limited, else the scene's or the default;
/// with a pass range, the range's end.
fn planned_passes(scene: &Scene, settings: &RenderSettings) -> Option<u64> {
    if let Some(r) = &settings.pass_range {
        return Some(r.end);
    }
    match (settings.spp, settings.time_limit) {
        (Some(n), _) => Some(n as u64),
        (None, Some(_)) => None,
        (None, None) => Some(scene.defaults().spp.unwrap_or(DEFAULT_SPP) as u64),
    }
}

/// Samples per pixel when neither the settings nor the scene say.
pub const DEFAULT_SPP: u32 = 64;

/// "64 passes × 8 samples per pixel = 512 spp" (or "64 passes = 64 spp" at one sample a pass):
/// what a render accumulated, as the summary and the progress lines print it.
pub fn describe_samples(passes: u64, samples_per_pass: u64) -> String {
    let plural = |n: u64, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "es" });
    if samples_per_pass == 1 {
        format!("{} = {passes} spp", plural(passes, "pass"))
    } else {
        format!(
            "{} × {samples_per_pass} samples per pixel = {} spp",
            plural(passes, "pass"),
            passes * samples_per_pass
        )
    }
}

/// Progress as the render loop reports it.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Passes done.
    pub passes: u64,
    /// Camera samples per pixel in each pass.
    pub samples_per_pass: u64,
    /// Passes planned, when known (not for time-limited renders).
    pub planned: Option<u64>,
    /// Time spent rendering so far.
    pub elapsed: Duration,
    /// The time budget, if any.
    pub time_limit: Option<Duration>,
}

/// Receives progress and may cancel; implemented by the CLI's progress bar and by embedders.
pub trait RenderObserver {
    /// Called once before the first pass, with the plan the renderer chose.
    fn started(&mut self, _plan: &str) {}
    /// Called after every batch of passes.
    fn progress(&mut self, _progress: &Progress) {}
    /// Called after every batch with the accumulation state so far (checkpoints, convergence
    /// snapshots). An error stops the render and is returned by [`render`].
    fn batch_done(&mut self, _film: &Film, _progress: &Progress) -> Result<()> {
        Ok(())
    }
    /// Polled between batches: return true to stop early (the passes so far are kept).
    fn cancelled(&self) -> bool {
        false
    }
}

/// An observer that ignores everything.
pub struct Silent;
impl RenderObserver for Silent {}

/// Statistics of a finished render.
#[derive(Clone, Debug)]
pub struct RenderStats {
    /// Wall-clock seconds spent in passes (scene loading and Embree build excluded).
    pub seconds: f64,
    /// Passes accumulated.
    pub passes: u64,
    /// Camera samples per pixel in each pass (S for instant radiosity, 1 for the path tracer):
    /// the image holds `passes × samples_per_pass` samples per pixel.
    pub samples_per_pass: u64,
    /// Rays by kind, and counted anomalies.
    pub rays: RayCounts,
    /// True when the observer cancelled before the planned end.
    pub cancelled: bool,
    /// The plan line.
    pub plan: String,
    /// Threads used.
    pub threads: usize,
    /// Fireflies summed over all passes: pixels whose pass value is at least [`FIREFLY_STOPS`]
    /// stops above the pass's median non-zero pixel (see `render/fireflies.rs`).
    pub fireflies: u64,
    /// The most fireflies in any one pass.
    pub max_pass_fireflies: u64,
}

impl RenderStats {
    /// Camera samples per pixel accumulated: passes × samples per pass.
    pub fn samples_per_pixel(&self) -> u64 {
        self.passes * self.samples_per_pass
    }

    /// Ray queries per second.
    pub fn rays_per_second(&self) -> f64 {
        if self.seconds > 0.0 {
            self.rays.total() as f64 / self.seconds
        } else {
            0.0
        }
    }
}

/// A finished render: the accumulation buffer and what it took.
pub struct RenderOutput {
    /// The film (sums over passes, mergeable).
    pub film: Film,
    /// Statistics.
    pub stats: RenderStats,
    /// Header data for the output image.
    pub metadata: ImageMetadata,
    /// Residual (compensation) rays traced per pixel, row-major: where the compensation of the
    /// bound was spent (all zero for integrators without residual rays).
    pub residual_rays: Vec<u64>,
}

/// Renders `scene` with `settings`, reporting to `observer`.
///
/// # Errors
/// Invalid settings (resolution, zero spp, thread pool), never a panic.
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    observer: &mut dyn RenderObserver,
) -> Result<RenderOutput> {
    let (width, height) = settings.resolution.unwrap_or(scene.resolution());
    crate::scene::load::validate_resolution(width, height)?;
    let camera = Camera::new(scene.camera(), width, height)?;
    if settings.spp == Some(0) {
        return Err(Error::Settings("spp must be at least 1".into()));
    }
    let planned = planned_passes(scene, settings);
    if let Some(t) = settings.time_limit {
        if t.is_zero() {
            return Err(Error::Settings("time limit must be positive".into()));
        }
    }
    let start = check_pass_range(settings)?;
    let threads = match settings.threads {
        Some(0) => return Err(Error::Settings("threads must be at least 1".into())),
        Some(n) => n,
        None => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("radiant-{i}"))
        .build()
        .map_err(|e| Error::Settings(format!("cannot start {threads} threads: {e}")))?;

    let integrator = Integrator::new(
        settings.integrator,
        settings.max_depth,
        &ir_settings(settings),
        scene,
        (width, height),
    )?;
    let mut film = match &settings.resume {
        None => {
            let (vpl_paths, direct_vpls) = integrator.vpl_set_size();
            crate::limits::check_render_memory(
                scene,
                settings.integrator,
                vpl_paths,
                direct_vpls,
                width,
                height,
                MAX_BATCH_PASSES,
            )?;
            Film::starting_at(width, height, start)?
        }
        Some(f) => {
            if (f.width(), f.height()) != (width, height) {
                return Err(Error::Settings(format!(
                    "cannot resume a {}x{} film in a {width}x{height} render",
                    f.width(),
                    f.height()
                )));
            }
            if let Some(p) = planned.filter(|&p| f.next_pass() > p) {
                return Err(Error::Settings(format!(
                    "cannot resume a film of {} passes in a render of {p}",
                    f.next_pass()
                )));
            }
            let held = f.pass_ranges();
            if !((held.is_empty() && f.next_pass() == start) || held == [start..f.next_pass()]) {
                return Err(Error::Settings(format!(
                    "cannot resume a film of passes {} in a render that starts at pass {start}",
                    crate::film::format_ranges(&held)
                )));
            }
            f.clone()
        }
    };
    let resumed_at = film.next_pass();
    let per_pass = integrator.samples_per_pass() as u64;
    // Stratifying kinds (jittered) need the sample count; 0 = unknown (time-limited renders).
    // A part's sequences are those of the whole render: its total, not its range's end.
    let total = match settings.pass_range {
        Some(_) => settings.spp.map(u64::from),
        None => planned,
    };
    let sampler = Sampler::new(settings.sampler, settings.seed, (width, height))
        .with_samples_per_pixel(
            total
                .map(|p| (p * per_pass).min(u32::MAX as u64) as u32)
                .unwrap_or(0),
        );
    // Caustic splats are lists, not films: a pass holds what it splats, on average at most
    // about one entry (16 bytes) per caustic path; keep a batch's splats under 256 MiB.
    let splat_bytes = integrator.caustic_paths_per_pass() as u64 * 16;
    let max_batch = ((256u64 << 20) / splat_bytes.max(1)).clamp(1, MAX_BATCH_PASSES);
    let plan = integrator.plan(scene);
    observer.started(&plan);

    let mut residual_rays = vec![0u64; width as usize * height as usize];
    let mut rays = RayCounts::default();
    let (mut fireflies, mut max_pass_fireflies) = (0u64, 0u64);
    let clock = Instant::now();
    let mut batch: u64 = 1;
    let mut cancelled = false;
    loop {
        let done = film.next_pass();
        let remaining = planned.map(|p| p.saturating_sub(done)).unwrap_or(u64::MAX);
        if remaining == 0 {
            break;
        }
        let elapsed = clock.elapsed();
        // A batch never crosses a block boundary of the film's reduction tree.
        let mut count = batch
            .min(remaining)
            .min(max_batch)
            .min(film.passes_to_block_end());
        if let Some(limit) = settings.time_limit {
            // The last batch is cut to the passes that fit in the budget at the measured time
            // per pass (of this run: resumed passes took no time here), so a short budget loses
            // less than one pass, not a whole quarter-second batch; none fits: stop.
            let run = done - resumed_at;
            if run > 0 {
                let seconds_per_pass = elapsed.as_secs_f64() / run as f64;
                let left = limit.as_secs_f64() - elapsed.as_secs_f64();
                let fit = (left / seconds_per_pass.max(1e-9)).floor();
                if !(fit >= 1.0) {
                    break;
                }
                count = count.min(fit as u64);
            }
        }
        if observer.cancelled() {
            cancelled = true;
            break;
        }
        let batch_start = Instant::now();
        let (batch_rays, pass_sums, pass_fireflies) = pool.install(|| {
            render_passes(
                scene,
                &integrator,
                &camera,
                &sampler,
                &mut film,
                done,
                count,
                &mut residual_rays,
            )
        });
        rays.add(&batch_rays);
        fireflies += pass_fireflies.iter().sum::<u64>();
        max_pass_fireflies = pass_fireflies
            .into_iter()
            .fold(max_pass_fireflies, u64::max);
        // The pass means belong to the open block: recorded before finish_passes closes it.
        let pixels = (width as f64) * (height as f64);
        for sum in pass_sums {
            film.record_pass_mean(sum / pixels);
        }
        film.finish_passes(count);
        let progress = Progress {
            passes: film.passes(),
            samples_per_pass: per_pass,
            planned: planned.map(|p| p - start),
            elapsed: clock.elapsed(),
            time_limit: settings.time_limit,
        };
        observer.progress(&progress);
        observer.batch_done(&film, &progress)?;
        // Aim for batches of about a quarter second: responsive cancellation, little overhead.
        let took = batch_start.elapsed().as_secs_f64().max(1e-6);
        batch = ((0.25 * count as f64 / took) as u64).clamp(1, max_batch);
    }
    let seconds = clock.elapsed().as_secs_f64();
    let metadata = ImageMetadata {
        integrator: integrator.kind().name().to_string(),
        sampler: settings.sampler.name().to_string(),
        samples: film.passes() * per_pass,
        passes: film.passes(),
        seconds,
        seed: settings.seed,
        scene: scene.name().to_string(),
        extra: vec![
            ("plan".into(), plan.clone()),
            ("threads".into(), threads.to_string()),
        ],
    };
    let stats = RenderStats {
        seconds,
        passes: film.passes(),
        samples_per_pass: per_pass,
        rays,
        cancelled,
        plan,
        threads,
        fireflies,
        max_pass_fireflies,
    };
    Ok(RenderOutput {
        film,
        stats,
        metadata,
        residual_rays,
    })
}

/// The first pass of the render (0, or the start of `pass_range`), after checking the range.
fn check_pass_range(settings: &RenderSettings) -> Result<u64> {
    let Some(r) = &settings.pass_range else {
        return Ok(0);
    };
    if r.start >= r.end {
        return Err(Error::Settings(format!(
            "pass range {}..{} is empty",
            r.start, r.end
        )));
    }
    if settings.time_limit.is_some() {
        return Err(Error::Settings(
            "a pass range renders exactly its passes: it cannot have a time limit".into(),
        ));
    }
    if let Some(total) = settings.spp.filter(|&n| r.end > u64::from(n)) {
        return Err(Error::Settings(format!(
            "pass range {}..{} ends after the render's {total} passes",
            r.start, r.end
        )));
    }
    if settings.spp.is_none() && settings.sampler == SamplerKind::Jittered {
        return Err(Error::Settings(
            "the jittered sampler stratifies over the render's total sample count: give the total (--spp) with a pass range".into(),
        ));
    }
    Film::starting_at(1, 1, r.start)?;
    Ok(r.start)
}

/// The sample streams and camera rays of camera sample `index` of the pixels `x0 .. x0 + lanes`
/// of row `y` (lanes ≥ 1; the entries from `lanes` on are copies of the first pixel's, unused).
/// Each stream is left after its film dimensions. A loop, not `std::array::from_fn`, whose
/// closure is kept out of line and then runs baseline x86-64 code inside the AVX2 row loop
/// (4 % of the path tracer's time in perf).
#[inline(always)]
fn camera_octet(
    sampler: &Sampler,
    camera: &Camera,
    x0: u32,
    y: u32,
    lanes: usize,
    index: u32,
) -> ([SampleStream; LANES], [Ray; LANES]) {
    let (first_stream, first_ray) = camera_lane(sampler, camera, x0, y, index);
    first_stream.prefetch_first_bounce();
    let mut streams = [first_stream; LANES];
    let mut rays = [first_ray; LANES];
    for i in 1..lanes.min(LANES) {
        (streams[i], rays[i]) = camera_lane(sampler, camera, x0 + i as u32, y, index);
        streams[i].prefetch_first_bounce();
    }
    (streams, rays)
}

/// The sample stream and camera ray of camera sample `index` of pixel (x, y), the stream left
/// after its film dimensions. The octets prefetch the first bounce block's table rows (read
/// after the pair's camera packet, by the first octet's gather at once, by the second's after
/// the first octet's); the path tracer's row wavefronts do not, since a row's streams are made
/// long before most of them are read (a prefetch when a lane takes its ray showed no gain,
/// docs/performance.md, "Twentieth round"). A function, not a closure: it must inline at
/// every call (an out-of-line closure is compiled for baseline x86-64), and closures in `let`
/// cannot carry `#[inline(always)]`.
#[inline(always)]
fn camera_lane(
    sampler: &Sampler,
    camera: &Camera,
    x: u32,
    y: u32,
    index: u32,
) -> (SampleStream, Ray) {
    let mut stream = sampler.pixel_sample(x, y, index);
    stream.seek(dim::FILM);
    let film_point = Vec2::new(x as f32, y as f32) + stream.next_2d();
    (stream, camera.generate_ray(film_point))
}

/// Adds passes `first .. first + count` to every pixel; returns the rays traced, each pass's
/// sum over all pixels (summed row by row in row order: deterministic) and each pass's fireflies.
fn render_passes(
    scene: &Scene,
    integrator: &Integrator,
    camera: &Camera,
    sampler: &Sampler,
    film: &mut Film,
    first: u64,
    count: u64,
    residual_rays: &mut [u64],
) -> (RayCounts, Vec<DVec3>, Vec<u64>) {
    // Every pass of the batch is prepared first (in parallel: a pass depends on its index only).
    let passes: Vec<PassData> = (first..first + count)
        .into_par_iter()
        .map(|pass| integrator.prepare_pass(scene, sampler, camera, pass))
        .collect();
    let mut prepared = RayCounts::default();
    for p in &passes {
        prepared.add(&p.rays());
    }
    let width = film.width() as usize;
    let per_pass = integrator.samples_per_pass();
    let histograms: Vec<_> = (0..count)
        .map(|_| fireflies::PassHistogram::new())
        .collect();
    let traced = film
        .rows_mut()
        .zip(residual_rays.par_chunks_mut(width.max(1)))
        // One row per task. Rayon's adaptive splitting otherwise stops at about a quarter of the
        // film per task on 2 threads, and a thread that finished its share could only wait for
        // the other's last quarter: perf sched showed one thread idle for about 40 ms at the end
        // of a 240 ms batch: 186 ms of the 4.2 CPU-s of a 2 s render, 4.4 % (docs/performance.md,
        // "Fourteenth round"). A row is 1-2 ms of work, so the tasks' overhead is negligible.
        .with_max_len(1)
        .map(|(mut row, residual_row)| {
            let mut counts = RayCounts::default();
            let mut row_sums = vec![DVec3::ZERO; count as usize];
            let mut row_histogram = fireflies::RowHistogram::new();
            // The path tracer takes a row's paths as one wavefront (`radiance_wavefront`); the
            // octets below then only add its values to the film.
            let wavefront = match integrator {
                Integrator::Path(tracer) => Some(tracer),
                Integrator::Ir(..) => None,
            };
            let (mut row_rays, mut row_streams, mut row_values) =
                (Vec::new(), Vec::new(), Vec::new());
            let mut packet = Packet16::new();
            // The row loop in AVX2 + FMA where the CPU has them (`simd`), with the camera ray,
            // the pixel's sample stream and the film update inlined: compiled for baseline
            // x86-64, the row closure held 8.2 % of perf's samples of the path tracer (Cornell
            // box 256²), the out-of-line `Sampler::pixel_sample` another 1.3 %.
            simd::with_avx2_fma(
                #[inline(always)]
                || {
                    for (((pass, data), row_sum), histogram) in (first..first + count)
                        .zip(&passes)
                        .zip(row_sums.iter_mut())
                        .zip(&histograms)
                    {
                        let mut splats = data.splats(row.y).iter().peekable();
                        let row_start = row.y * width as u32;
                        if let Some(tracer) = wavefront {
                            // One camera sample per pixel and pass (`samples_per_pass`).
                            debug_assert_eq!(per_pass, 1);
                            let index = pass.min(u32::MAX as u64) as u32;
                            row_rays.clear();
                            row_streams.clear();
                            for x in 0..row.width() {
                                let (stream, ray) = camera_lane(sampler, camera, x, row.y, index);
                                row_streams.push(stream);
                                row_rays.push(ray);
                            }
                            row_values.clear();
                            row_values.resize(row_rays.len(), Vec3::ZERO);
                            tracer.radiance_wavefront(
                                scene,
                                &row_rays,
                                &mut row_streams,
                                &mut counts,
                                &mut row_values,
                            );
                        }
                        // Octets of neighbouring pixels: their paths of the same camera sample
                        // are traced together (see `Integrator::radiance_octet`).
                        // Two neighbouring octets at a time: each camera sample's rays of their
                        // 16 pixels are one coherent packet (camera rays in coherent packets of
                        // 16 ran 3.2× as fast as incoherent ones on the Cornell box and 1.8× on
                        // a million triangles in the rays bench, and 2.2× / 1.15× as fast as
                        // coherent ones of 8; docs/performance.md, "Twenty-first round").
                        const PAIR: usize = 2 * LANES;
                        const _: () = assert!(PAIR == 16, "a pair of octets is one Packet16");
                        for x0 in (0..row.width()).step_by(PAIR) {
                            let pixels = (row.width() - x0).min(PAIR as u32) as usize;
                            // The pair's octets: their first pixel (within the pair) and width.
                            let octets = [
                                (0, pixels.min(LANES)),
                                (LANES, pixels.saturating_sub(LANES)),
                            ];
                            let mut values = [Vec3::ZERO; PAIR];
                            let mut residual = [0u64; PAIR];
                            let octet_samples = if wavefront.is_some() {
                                let x0 = x0 as usize;
                                values[..pixels].copy_from_slice(&row_values[x0..x0 + pixels]);
                                0
                            } else {
                                per_pass
                            };
                            for sample in 0..octet_samples {
                                let index = (pass * per_pass as u64 + sample as u64)
                                    .min(u32::MAX as u64)
                                    as u32;
                                let mut rays = [Ray::new(Vec3::ZERO, Vec3::Z); PAIR];
                                let mut streams = [None; 2];
                                for (&(first, lanes), streams) in octets.iter().zip(&mut streams) {
                                    if lanes > 0 {
                                        let (s, r) = camera_octet(
                                            sampler,
                                            camera,
                                            x0 + first as u32,
                                            row.y,
                                            lanes,
                                            index,
                                        );
                                        rays[first..first + lanes].copy_from_slice(&r[..lanes]);
                                        *streams = Some(s);
                                    }
                                }
                                let mut hits = [None; PAIR];
                                scene.intersect16(
                                    &mut packet,
                                    &rays[..pixels],
                                    &mut hits[..pixels],
                                    Coherence::Coherent,
                                );
                                for (&(first, lanes), streams) in octets.iter().zip(&mut streams) {
                                    let Some(streams) = streams else {
                                        continue;
                                    };
                                    let octet = first..first + lanes;
                                    let mut out = [Vec3::ZERO; LANES];
                                    integrator.radiance_octet(
                                        scene,
                                        data,
                                        sample,
                                        (&rays[octet.clone()], Some(&hits[octet.clone()])),
                                        &mut streams[..lanes],
                                        &mut counts,
                                        &mut out[..lanes],
                                        &mut residual[octet.clone()],
                                    );
                                    for (v, o) in values[octet].iter_mut().zip(out) {
                                        *v += o;
                                    }
                                }
                            }
                            for (i, (mut value, residual)) in
                                values.into_iter().zip(residual).take(pixels).enumerate()
                            {
                                let x = x0 + i as u32;
                                // The pixel's pass value: the mean of its camera samples of this
                                // pass.
                                value /= per_pass as f32;
                                while let Some((_, s)) =
                                    splats.next_if(|(p, _)| *p == row_start + x)
                                {
                                    value += *s;
                                }
                                // A non-finite or negative sample is a bug somewhere below. It is
                                // counted, and kept, so that it shows in the image and fails the
                                // tests; never scrubbed.
                                if !(value.is_finite() && value.min_element() >= 0.0) {
                                    counts.invalid_samples += 1;
                                }
                                row.add(x, value);
                                row_histogram.record(value);
                                *row_sum += value.as_dvec3();
                                residual_row[x as usize] += residual;
                            }
                        }
                        row_histogram.flush_into(histogram);
                    }
                },
            );
            (counts, row_sums)
        })
        .collect::<Vec<_>>();
    let mut pass_sums = vec![DVec3::ZERO; count as usize];
    for (counts, row_sums) in traced {
        prepared.add(&counts);
        for (total, row) in pass_sums.iter_mut().zip(row_sums) {
            *total += row;
        }
    }
    let pass_fireflies = histograms.iter().map(|h| h.fireflies()).collect();
    (prepared, pass_sums, pass_fireflies)
}
