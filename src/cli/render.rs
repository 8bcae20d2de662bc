//! `radiant render`: render a scene to EXR + PNG and print a summary.

use super::args::ProgressMode;
use super::progress;
use clap::Args;
use radiant::film::{write_exr, write_png_preview};
use radiant::render::{render, RenderSettings};
use radiant::scene::Scene;
use radiant::{Error, Result};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene file (scene.toml), a folder holding one, or an embedded scene name [default: cornell-box].
    pub scene: Option<String>,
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
    /// Instant radiosity: light paths per pass.
    #[arg(long, value_name = "N")]
    pub vpl_paths: Option<u32>,
    /// Instant radiosity: camera samples per pixel per pass, each with its own interleaved VPL subset.
    #[arg(long, value_name = "S")]
    pub samples_per_pass: Option<u32>,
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
}

/// The scene named on the command line: a scene file or folder on disk, else an embedded scene.
pub fn open_scene(arg: Option<&str>) -> Result<Scene> {
    match arg {
        None => Scene::embedded("cornell-box"),
        Some(s) => {
            let path = Path::new(s);
            if path.exists() {
                Scene::load(path)
            } else if radiant::scene::load::embedded_names().contains(&s) {
                Scene::embedded(s)
            } else {
                Err(Error::io(
                    path,
                    "cannot open scene",
                    std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        format!(
                            "no such file, and no embedded scene of that name (embedded: {})",
                            radiant::scene::load::embedded_names().join(", ")
                        ),
                    ),
                ))
            }
        }
    }
}

pub fn render_command(args: RenderArgs) -> Result<ExitCode> {
    let scene = open_scene(args.scene.as_deref())?;
    let settings = settings_from(&args, &scene)?;
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.exr", scene.name())));
    if output.extension().and_then(|e| e.to_str()) != Some("exr") {
        return Err(Error::Settings(format!(
            "output {} must end in .exr",
            output.display()
        )));
    }
    let preview = output.with_extension("png");
    let mut observer = progress::Reporter::new(args.progress, settings.time_limit);
    let result = render(&scene, &settings, &mut observer)?;
    observer.finish();

    let image = result.film.mean();
    write_exr(&output, &image, &result.metadata)?;
    write_png_preview(&preview, &image)?;
    if let Some(path) = &args.residual_map {
        // Every camera vertex traces one short residual ray per sample; the map shows the excess
        // over that floor (the median pixel), where the recursion in corners and creases spends
        // its rays.
        let mut sorted = result.residual_rays.clone();
        sorted.sort_unstable();
        let min = sorted.get(sorted.len() / 2).copied().unwrap_or(0);
        let max = result.residual_rays.iter().copied().max().unwrap_or(0);
        let span = (max - min).max(1) as f32;
        let map = radiant::film::Image::from_fn(result.film.width(), result.film.height(), |i| {
            glam::Vec3::splat(result.residual_rays[i].saturating_sub(min) as f32 / span)
        });
        write_png_preview(path, &map)?;
        eprintln!(
            "  residual rays: {} in all, {min} to {max} per pixel; map (black {min}, white {max}) in {}",
            result.stats.rays.residual,
            path.display()
        );
    }

    let s = &result.stats;
    let (w, h) = (result.film.width(), result.film.height());
    eprintln!(
        "radiant: {} ({w}x{h}) with {}/{}: {} spp in {:.2} s",
        scene.name(),
        settings.integrator.name(),
        settings.sampler.name(),
        s.passes,
        s.seconds
    );
    eprintln!("  plan: {}", s.plan);
    eprintln!(
        "  rays: {:.2} M closest-hit + {:.2} M shadow = {:.2} Mrays/s on {} threads",
        s.rays.closest as f64 * 1e-6,
        s.rays.shadow as f64 * 1e-6,
        s.rays_per_second() * 1e-6,
        s.threads
    );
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
    if s.rays.invalid_samples > 0 || s.rays.capped_paths > 0 {
        eprintln!(
            "  warning: {} invalid (NaN/Inf/negative) samples, {} paths cut by the safety depth cap",
            s.rays.invalid_samples, s.rays.capped_paths
        );
    }
    eprintln!("  wrote {} and {}", output.display(), preview.display());
    Ok(ExitCode::SUCCESS)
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
            samples_per_pass: args.samples_per_pass,
        },
    })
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
