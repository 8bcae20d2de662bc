//! `radiant render`: render a scene to EXR + PNG and print a summary.
//!
//! Faults: output paths are checked before rendering (a probe file is created and removed in the
//! output folder), so a bad path fails in a second, not after the render. `--checkpoint` saves
//! the film every `--checkpoint-interval` seconds and at the end; `--resume` continues from one.
//! SIGINT/SIGTERM stop the render at the next batch boundary (a pass boundary); the image so far
//! is written with its true sample count and the exit status is 128 + signal (130, 143). A second
//! signal exits at once with that status.
//!
//! Split renders: `--pass-range A..B` (or `--share I/K` of `--spp` passes) renders only those
//! passes, and `--partial FILE` writes the film for `radiant merge` (an image only with `-o`). The
//! part file is written only when the range is complete; an interrupted part leaves its
//! checkpoint, from which `--resume` finishes it.

use super::args::ProgressMode;
use super::progress;
use clap::Args;
use radiant::film::{write_exr, write_png_preview, Checkpoint, Film, SECONDS_KEY};
use radiant::render::{checkpoint_settings, render, Progress, RenderObserver, RenderSettings};
use radiant::scene::Scene;
use radiant::{Error, Result};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene file (scene.toml, or a glTF 2.0 .gltf/.glb), a folder holding a scene.toml, or an
    /// embedded scene name [default: cornell-box].
    pub scene: Option<String>,
    /// glTF scenes: the camera to render, by its (or its node's) name [default: the first].
    #[arg(long, value_name = "NAME")]
    pub camera: Option<String>,
    /// Output EXR; the PNG preview is written beside it [default: <scene name>.exr].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Passes to render (path tracing: samples per pixel) [default: the scene's, else 64].
    #[arg(long, visible_alias = "passes", conflicts_with = "time")]
    pub spp: Option<u32>,
    /// Render for this many seconds of wall-clock time instead of a fixed sample count.
    #[arg(long, value_name = "SECONDS")]
    pub time: Option<f64>,
    /// Film size, e.g. 256x256 [default: the scene's].
    #[arg(long, value_name = "WxH", value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Seed of the sampler's scrambling.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Estimator: ir (bounded + compensated, the default), ir-clamped, ir-unbounded, path.
    #[arg(long)]
    pub integrator: Option<String>,
    /// Instant radiosity: the bound b on the geometric term, in 1/length² of the scene's units
    /// ("inf" for none) [default: (10 / bounding-box diagonal)²].
    #[arg(long, value_name = "B")]
    pub bound: Option<f32>,
    /// Instant radiosity: light paths per pass [default: 48 per camera sample of the pass, 24 in a scene with glossy lobes].
    #[arg(long, value_name = "N")]
    pub vpl_paths: Option<u32>,
    /// Instant radiosity: camera samples per pixel per pass, each with its own interleaved VPL subset.
    #[arg(long, value_name = "S")]
    pub samples_per_pass: Option<u32>,
    /// Instant radiosity: emitter VPLs per pass (the direct light), from a sequence of their own
    /// [default: two per camera sample of the pass].
    #[arg(long, value_name = "N")]
    pub direct_vpls: Option<u32>,
    /// Instant radiosity: caustic light paths per pass, per pixel of the film [default: 1].
    #[arg(long, value_name = "K")]
    pub caustic_paths: Option<f32>,
    /// Instant radiosity: how light through mirrors, glass and near-specular lobes reaching a
    /// camera-seen point is estimated: mis (light tracing and camera gathering, power
    /// heuristic; the default), light (light tracing only), gather (camera gathering only).
    #[arg(long, value_name = "STRATEGY", value_parser = parse_caustics)]
    pub caustics: Option<radiant::vpl::CausticStrategy>,
    /// Instant radiosity: Phong exponent from which a glossy lobe is sampled like a mirror and
    /// never connected to a VPL ("inf": only mirror and glass) [default: 100].
    #[arg(long, value_name = "N")]
    pub near_specular: Option<f32>,
    /// Instant radiosity: a VPL whose term at each of 8 neighbouring receivers is below T times
    /// that receiver's unoccluded VPL sum traces its shadow rays only with probability
    /// max(term/(T x sum)), weighted by the inverse, around the share of the receiver's strong
    /// VPLs it sees (unbiased, never negative; 0 traces every ray) [default: 0.2].
    #[arg(long, value_name = "T")]
    pub shadow_cull: Option<f32>,
    /// Point set: see `--help` of the sampling layer (random, …).
    #[arg(long)]
    pub sampler: Option<String>,
    /// Cap on path vertices (biased; for debugging) [default: Russian roulette only].
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Also write a PNG of where the residual (compensation) rays were spent: rays per pixel,
    /// from the fewest (black) to the most (white).
    #[arg(long, value_name = "PNG")]
    pub residual_map: Option<PathBuf>,
    /// How progress is shown on stderr.
    #[arg(long, value_enum, default_value_t = ProgressMode::Auto)]
    pub progress: ProgressMode,
    /// Save the accumulation state here (atomically) every --checkpoint-interval seconds and at
    /// the end, for --resume.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub checkpoint_interval: f64,
    /// Continue from a checkpoint written with the same settings; the result equals an
    /// uninterrupted render bitwise.
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
    /// Render only passes A..B-1 of the render's sequences (A a multiple of the pass block, 16);
    /// --spp is then the whole render's total. For split renders: see --partial, `radiant merge`.
    #[arg(long, value_name = "A..B", value_parser = parse_pass_range, conflicts_with_all = ["time", "share"])]
    pub pass_range: Option<Range<u64>>,
    /// Render share I (from 0) of K of the --spp passes, split in whole blocks: array task I of K
    /// (e.g. --share "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" with --array=0-(K-1)).
    #[arg(long, value_name = "I/K", value_parser = parse_share, requires = "spp", conflicts_with = "time")]
    pub share: Option<(u64, u64)>,
    /// Write the film of the rendered passes (sums, pass range, the render's identity) here, for
    /// `radiant merge`; written only when every pass of the range is done. No image is written
    /// then unless -o is given.
    #[arg(long, value_name = "FILE")]
    pub partial: Option<PathBuf>,
}

/// Most worker threads accepted (more is a typo, and would fail in thread creation).
const MAX_THREADS: usize = 4096;

/// The scene named on the command line: a scene file or folder on disk, else an embedded scene.
pub fn open_scene(arg: Option<&str>) -> Result<Scene> {
    open_scene_with_camera(arg, None)
}

/// As [`open_scene`], rendering a glTF scene through the camera named `camera`.
pub fn open_scene_with_camera(arg: Option<&str>, camera: Option<&str>) -> Result<Scene> {
    let gltf = arg.is_some_and(|s| {
        let e = s.to_ascii_lowercase();
        e.ends_with(".gltf") || e.ends_with(".glb")
    });
    if camera.is_some() && !gltf {
        return Err(Error::Settings(
            "--camera applies only to glTF scenes (.gltf, .glb); a scene.toml has one [camera]"
                .into(),
        ));
    }
    if let (true, Some(s)) = (gltf, arg) {
        let desc = radiant::scene::load::load_gltf_file(Path::new(s), camera)?;
        radiant::limits::check_geometry_memory(&desc.mesh)?;
        return Scene::new(desc);
    }
    match arg {
        None => Scene::embedded("cornell-box"),
        Some(s) => Scene::open(s),
    }
}

pub fn render_command(args: RenderArgs) -> Result<ExitCode> {
    let scene = open_scene_with_camera(args.scene.as_deref(), args.camera.as_deref())?;
    let mut settings = settings_from(&args, &scene)?;
    // A part writes its film; an image only when asked for.
    let output = match (&args.output, &args.partial) {
        (Some(o), _) => Some(o.clone()),
        (None, Some(_)) => None,
        (None, None) => Some(PathBuf::from(format!("{}.exr", scene.name()))),
    };
    if let Some(output) = &output {
        check_image_path(output)?;
    }
    for path in [&args.checkpoint, &args.partial].into_iter().flatten() {
        check_writable(path)?;
    }
    let interval = args.checkpoint_interval;
    if !(interval.is_finite() && (0.0..1e9).contains(&interval)) {
        return Err(Error::Settings(format!(
            "--checkpoint-interval {interval}: expected a number of seconds, at least 0"
        )));
    }
    let identity = checkpoint_settings(&scene, &settings);
    if let Some(path) = &args.resume {
        let checkpoint = Checkpoint::read(path)?;
        checkpoint.check_settings(&identity, path)?;
        settings.resume = Some(checkpoint.film);
    }

    let signal = install_signal_handlers()?;
    let mut reporter = progress::Reporter::new(args.progress, settings.time_limit);
    let mut observer = Session {
        reporter: &mut reporter,
        checkpoint: args.checkpoint.as_deref(),
        interval: Duration::from_secs_f64(interval),
        last_checkpoint: Instant::now(),
        identity: &identity,
        signal: &signal,
    };
    let result = render(&scene, &settings, &mut observer)?;
    reporter.finish();
    if let Some(path) = &args.checkpoint {
        Checkpoint::save(path, &identity, &result.film)?;
    }

    // A part is written only when its range is done (a cancelled render stopped before it).
    let interrupted = result.stats.cancelled;
    if let (Some(path), false) = (&args.partial, interrupted) {
        let requested = settings
            .pass_range
            .clone()
            .unwrap_or(0..result.film.next_pass());
        let info = [
            (SECONDS_KEY.to_string(), result.stats.seconds.to_string()),
            (
                "pass range".to_string(),
                format!("{}..{}", requested.start, requested.end),
            ),
        ];
        Checkpoint::save_with_info(path, &identity, &info, &result.film)?;
    }
    if let Some(output) = &output {
        let image = result.film.mean();
        write_exr(output, &image, &result.metadata)?;
        write_png_preview(&output.with_extension("png"), &image)?;
    }
    if let Some(path) = &args.residual_map {
        // Black where the fewest rays were traced (none where nothing lies within their range,
        // `ResidualReach`), white where the most: the recursion in corners and creases.
        let min = result.residual_rays.iter().copied().min().unwrap_or(0);
        let max = result.residual_rays.iter().copied().max().unwrap_or(0);
        let span = (max - min).max(1) as f32;
        let map = radiant::film::Image::from_fn(result.film.width(), result.film.height(), |i| {
            glam::Vec3::splat(result.residual_rays[i].saturating_sub(min) as f32 / span)
        });
        write_png_preview(path, &map)?;
        eprintln!(
            "  residual-ray map: {min} to {max} rays per pixel (black to white) in {}",
            path.display()
        );
    }

    let s = &result.stats;
    let (w, h) = (result.film.width(), result.film.height());
    eprintln!(
        "radiant: {} ({w}x{h}) with {}/{}: {} in {:.2} s",
        scene.name(),
        settings.integrator.name(),
        settings.sampler.name(),
        radiant::render::describe_samples(s.passes, s.samples_per_pass),
        s.seconds
    );
    if let Some(path) = &args.resume {
        let from = settings.resume.as_ref().map_or(0, Film::passes);
        eprintln!(
            "  resumed from {} at pass {from}; {} passes rendered in this run",
            path.display(),
            s.passes.saturating_sub(from)
        );
    }
    eprintln!("  plan: {}", s.plan);
    eprintln!(
        "  rays: {:.2} M closest-hit + {:.2} M shadow = {:.2} Mrays/s on {} threads",
        s.rays.closest as f64 * 1e-6,
        s.rays.shadow as f64 * 1e-6,
        s.rays_per_second() * 1e-6,
        s.threads
    );
    if s.rays.residual + s.rays.residual_skipped > 0 {
        eprintln!(
            "  residual rays: {:.2} M traced, {:.2} M left out (nothing within their range)",
            s.rays.residual as f64 * 1e-6,
            s.rays.residual_skipped as f64 * 1e-6
        );
    }
    eprintln!(
        "  fireflies: {} pixel values >= 2^{} x their pass median (at most {} in one pass)",
        s.fireflies,
        radiant::render::FIREFLY_STOPS,
        s.max_pass_fireflies
    );
    let ls = scene.stats();
    eprintln!(
        "  scene: {} triangles, {} lights, {} degenerate triangles skipped{}",
        ls.triangles,
        scene.lights().lights().len(),
        ls.degenerate_triangles,
        match ls.degenerate_examples.first() {
            Some(loc) => format!(" (first at {loc})"),
            None => String::new(),
        }
    );
    for note in scene.notes() {
        eprintln!("  note: {note}");
    }
    if !ls.ignored_statements.is_empty() {
        let counts: Vec<String> = ls
            .ignored_statements
            .iter()
            .map(|(what, n)| format!("{what} ×{n}"))
            .collect();
        eprintln!("  read but not used: {}", counts.join(", "));
    }
    if s.rays.invalid_samples > 0 || s.rays.capped_paths > 0 {
        eprintln!(
            "  warning: {} invalid (NaN/Inf/negative) samples, {} paths cut by the safety depth cap",
            s.rays.invalid_samples, s.rays.capped_paths
        );
    }
    if let Some(output) = &output {
        eprintln!(
            "  wrote {} and {}",
            output.display(),
            output.with_extension("png").display()
        );
    }
    if let Some(path) = &args.partial {
        let ranges = radiant::film::format_ranges(&result.film.pass_ranges());
        if interrupted {
            eprintln!(
                "  part {} not written: interrupted with passes {ranges} done (finish it with --resume CHECKPOINT)",
                path.display()
            );
        } else {
            eprintln!("  wrote part {} (passes {ranges})", path.display());
        }
    }
    if let Some(path) = &args.checkpoint {
        eprintln!("  checkpoint {} holds {} passes", path.display(), s.passes);
    }
    match signal.load(Ordering::SeqCst) {
        0 => Ok(ExitCode::SUCCESS),
        sig => {
            eprintln!(
                "radiant: interrupted by {}: stopped after {} passes",
                signal_name(sig),
                s.passes
            );
            Ok(ExitCode::from((128 + sig).min(255) as u8))
        }
    }
}

/// The render loop's observer in the CLI: progress, periodic checkpoints, and signals.
struct Session<'a> {
    reporter: &'a mut progress::Reporter,
    checkpoint: Option<&'a Path>,
    interval: Duration,
    last_checkpoint: Instant,
    identity: &'a [(String, String)],
    signal: &'a AtomicUsize,
}

impl RenderObserver for Session<'_> {
    fn started(&mut self, plan: &str) {
        self.reporter.started(plan);
    }
    fn progress(&mut self, p: &Progress) {
        self.reporter.progress(p);
    }
    fn batch_done(&mut self, film: &Film, _: &Progress) -> Result<()> {
        if let Some(path) = self.checkpoint {
            if self.last_checkpoint.elapsed() >= self.interval {
                Checkpoint::save(path, self.identity, film)?;
                self.last_checkpoint = Instant::now();
            }
        }
        Ok(())
    }
    fn cancelled(&self) -> bool {
        self.signal.load(Ordering::SeqCst) != 0
    }
}

/// SIGINT and SIGTERM set a flag (the signal number) that the render loop polls between batches;
/// a second one exits at once with status 128 + signal.
fn install_signal_handlers() -> Result<Arc<AtomicUsize>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let signal = Arc::new(AtomicUsize::new(0));
    let armed = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        // The shutdown action must be registered first: it sees `armed` before this signal sets it.
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&armed))
            .and_then(|_| signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize))
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&armed)))
            .map_err(|e| Error::Settings(format!("cannot install signal handlers: {e}")))?;
    }
    Ok(signal)
}

fn signal_name(sig: usize) -> &'static str {
    match sig as i32 {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// Checks an output image path: it ends in `.exr`, and it and its PNG preview can be written.
pub(super) fn check_image_path(output: &Path) -> Result<()> {
    if output.extension().and_then(|e| e.to_str()) != Some("exr") {
        return Err(Error::Settings(format!(
            "output {} must end in .exr",
            output.display()
        )));
    }
    check_writable(output)?;
    check_writable(&output.with_extension("png"))
}

/// Checks, before rendering, that `path` can be written: its folder exists and is a folder,
/// `path` is not a folder, and a probe file can be created (and is removed) in the folder.
pub(super) fn check_writable(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let fail = |what: String| Error::io(path, "cannot write", std::io::Error::other(what));
    if !dir.exists() {
        return Err(fail(format!("folder {} does not exist", dir.display())));
    }
    if !dir.is_dir() {
        return Err(fail(format!("{} is not a folder", dir.display())));
    }
    if path.is_dir() {
        return Err(fail("it is a directory; expected a file name".into()));
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let probe = dir.join(format!(".{name}.probe-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(fail(format!(
            "cannot create files in folder {}: {e}",
            dir.display()
        ))),
    }
}

/// Arguments ("low args") to validated library settings ("high args"); scene defaults fill gaps.
pub fn settings_from(args: &RenderArgs, scene: &Scene) -> Result<RenderSettings> {
    let defaults = scene.defaults();
    let integrator = match args
        .integrator
        .as_deref()
        .or(defaults.integrator.as_deref())
    {
        None => Default::default(),
        Some(name) => radiant::integrator::IntegratorKind::from_name(name).ok_or_else(|| {
            Error::Settings(format!(
                "unknown integrator \"{name}\"; expected one of: {}",
                radiant::integrator::IntegratorKind::ALL
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?,
    };
    let sampler = match args.sampler.as_deref().or(defaults.sampler.as_deref()) {
        None => Default::default(),
        Some(name) => radiant::sampling::SamplerKind::from_name(name).ok_or_else(|| {
            Error::Settings(format!(
                "unknown sampler \"{name}\"; expected one of: {}",
                radiant::sampling::SamplerKind::ALL
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?,
    };
    let time_limit = match args.time {
        None => None,
        Some(t) if t.is_finite() && t > 0.0 && t < 1e9 => Some(Duration::from_secs_f64(t)),
        Some(t) => {
            return Err(Error::Settings(format!(
                "--time {t}: expected a positive number of seconds"
            )))
        }
    };
    if let Some((w, h)) = args.resolution {
        radiant::scene::load::validate_resolution(w, h)?;
    }
    if let Some(n) = args.threads.filter(|&n| n > MAX_THREADS) {
        return Err(Error::Settings(format!(
            "--threads {n}: expected at most {MAX_THREADS}"
        )));
    }
    Ok(RenderSettings {
        integrator,
        sampler,
        seed: args.seed.or(defaults.seed).unwrap_or(0),
        spp: args.spp.or(if time_limit.is_some() {
            None
        } else {
            defaults.spp
        }),
        time_limit,
        resolution: args.resolution,
        threads: args.threads,
        max_depth: args.max_depth.or(defaults.max_depth),
        ir: radiant::integrator::IrSettings {
            bound: args.bound,
            vpl_paths: args.vpl_paths,
            direct_vpls: args.direct_vpls,
            samples_per_pass: args.samples_per_pass,
            caustic_paths_per_pixel: args.caustic_paths,
            caustics: args.caustics,
            near_specular: args.near_specular,
            shadow_cull: args.shadow_cull,
        },
        resume: None,
        pass_range: match (&args.pass_range, args.share, args.spp) {
            (Some(r), _, _) => Some(r.clone()),
            (None, Some((i, k)), Some(total)) => {
                Some(radiant::film::block_aligned_share(total.into(), i, k)?)
            }
            _ => None,
        },
    })
}

fn parse_caustics(s: &str) -> Result<radiant::vpl::CausticStrategy, String> {
    radiant::vpl::CausticStrategy::from_name(s)
        .ok_or_else(|| format!("\"{s}\": expected mis, light or gather"))
}

/// `A..B` with A < B.
fn parse_pass_range(s: &str) -> Result<Range<u64>, String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("\"{s}\": expected A..B, e.g. 0..64 (passes A to B-1)"))?;
    let num = |t: &str, what: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| format!("\"{s}\": {what} \"{t}\" is not a whole number"))
    };
    let (a, b) = (num(a, "start")?, num(b, "end")?);
    if a >= b {
        return Err(format!("\"{s}\": the range is empty (expected A < B)"));
    }
    Ok(a..b)
}

/// `I/K` with I < K.
fn parse_share(s: &str) -> Result<(u64, u64), String> {
    let (i, k) = s
        .split_once('/')
        .ok_or_else(|| format!("\"{s}\": expected I/K, e.g. 0/4 (share I of K, from 0)"))?;
    let num = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| format!("\"{s}\": \"{t}\" is not a whole number"))
    };
    let (i, k) = (num(i)?, num(k)?);
    if i >= k {
        return Err(format!("\"{s}\": expected I from 0 to K-1"));
    }
    Ok((i, k))
}

pub fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("\"{s}\": expected WIDTHxHEIGHT, e.g. 256x256"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("\"{s}\": width \"{w}\" is not a whole number"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("\"{s}\": height \"{h}\" is not a whole number"))?;
    Ok((w, h))
}
