//! Command-line front end: arguments (clap) to settings, progress on stderr, summary at the end.

mod args;
mod progress;

use args::{Cli, Command, RenderArgs};
use clap::Parser;
use radiant::film::{write_exr, write_png_preview};
use radiant::render::{render, RenderSettings};
use radiant::scene::Scene;
use radiant::{Error, Result};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// Runs the command line; `Err` is printed by `main` without a backtrace.
pub fn run() -> Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Render(args) => render_command(args),
        Command::Scenes => {
            for name in radiant::scene::load::embedded_names() {
                println!("{name}");
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The scene named on the command line: a scene file or folder on disk, else an embedded scene.
fn open_scene(arg: Option<&str>) -> Result<Scene> {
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

fn render_command(args: RenderArgs) -> Result<ExitCode> {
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
fn settings_from(args: &RenderArgs, scene: &Scene) -> Result<RenderSettings> {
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
    })
}
