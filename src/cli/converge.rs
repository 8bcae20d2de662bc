//! `radiant converge`: error against render time for several methods, written as CSV, plots and
//! a Markdown summary (see `radiant::converge`).

use super::args::ProgressMode;
use super::progress;
use super::render::open_scene;
use super::render::parse_resolution;
use clap::Args;
use radiant::converge::reference::load_progress;
use radiant::converge::report::{write_report, ReferenceInfo, SummaryContext};
use radiant::converge::{run_method, ConvergeSettings, EmitterMask, Method, Target};
use radiant::film::read_exr;
use radiant::{Error, Result};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Args, Debug)]
pub struct ConvergeArgs {
    /// Scene file (scene.toml), a folder holding one, or an embedded scene name [default: cornell-box].
    pub scene: Option<String>,
    /// Reference EXR (e.g. from `radiant reference`); without it the film's pass variance is
    /// reported as an estimate.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// A method INTEGRATOR:SAMPLER (repeat; the first is the baseline of the ratios).
    #[arg(long = "method", required = true)]
    pub methods: Vec<String>,
    /// Render seconds per method.
    #[arg(long, value_name = "SECONDS")]
    pub budget: f64,
    /// Checkpoints at budget/2^(n-1), …, budget/2, budget.
    #[arg(long, default_value_t = 7)]
    pub checkpoints: u32,
    /// Film size [default: the reference's, else the scene's].
    #[arg(long, value_name = "WxH", value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Output folder.
    #[arg(long, default_value = "convergence")]
    pub out: PathBuf,
    /// Seed of every run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Command line printed in the summary as the way to regenerate it.
    #[arg(long)]
    pub regenerate_with: Option<String>,
    /// How progress is shown on stderr.
    #[arg(long, value_enum, default_value_t = ProgressMode::Auto)]
    pub progress: ProgressMode,
}

pub fn converge_command(args: ConvergeArgs) -> Result<ExitCode> {
    let methods = args
        .methods
        .iter()
        .map(|m| Method::parse(m))
        .collect::<Result<Vec<_>>>()?;
    if !(args.budget.is_finite() && args.budget > 0.0 && args.budget < 1e7) {
        return Err(Error::Settings(format!(
            "--budget {}: expected a positive number of seconds",
            args.budget
        )));
    }
    if args.checkpoints == 0 || args.checkpoints > 40 {
        return Err(Error::Settings(format!(
            "--checkpoints {}: expected 1 to 40",
            args.checkpoints
        )));
    }
    let scene = open_scene(args.scene.as_deref())?;
    let reference = match &args.reference {
        Some(p) => Some(read_exr(p)?),
        None => None,
    };
    let resolution = match (args.resolution, &reference) {
        (Some(r), Some(img)) if r != (img.width(), img.height()) => {
            return Err(Error::Settings(format!(
                "--resolution {}x{} differs from the reference's {}x{}",
                r.0,
                r.1,
                img.width(),
                img.height()
            )))
        }
        (Some(r), _) => r,
        (None, Some(img)) => (img.width(), img.height()),
        (None, None) => scene.resolution(),
    };
    radiant::scene::load::validate_resolution(resolution.0, resolution.1)?;
    let mask = EmitterMask::from_camera(&scene, resolution)?;
    let settings = ConvergeSettings {
        budget: Duration::from_secs_f64(args.budget),
        checkpoints: args.checkpoints,
        resolution,
        seed: args.seed,
        threads: args.threads,
    };
    let mut curves = Vec::with_capacity(methods.len());
    for method in &methods {
        if args.progress != ProgressMode::None {
            eprintln!(
                "radiant: {} for {} s at {}x{}",
                method.label(),
                args.budget,
                resolution.0,
                resolution.1
            );
        }
        let mut display = progress::Reporter::new(args.progress, Some(settings.budget));
        let target = match &reference {
            Some(r) => Target::Reference(r),
            None => Target::PassVariance,
        };
        let curve = run_method(&scene, *method, &settings, target, &mask, &mut display)?;
        display.finish();
        if let Some(last) = curve.snapshots.last() {
            eprintln!(
                "  {}: {} passes in {:.2} s (+{:.3} s evaluating), RMSE {:.3e}, no-emitter {:.3e}, relMSE {:.3e}",
                method.label(),
                last.passes,
                curve.seconds,
                curve.evaluation_seconds,
                last.metrics.rmse,
                last.metrics.rmse_no_emitter,
                last.metrics.rel_mse
            );
        }
        // The final picture of each method, for side-by-side viewing.
        std::fs::create_dir_all(&args.out).map_err(|e| {
            radiant::Error::Settings(format!("cannot create {}: {e}", args.out.display()))
        })?;
        radiant::film::write_png_preview(
            &args
                .out
                .join(format!("final-{}.png", method.label().replace(':', "-"))),
            &curve.image,
        )?;
        curves.push(curve);
    }
    let reference_info = match &args.reference {
        Some(p) => {
            let progress = load_progress(p)?;
            Some(ReferenceInfo {
                path: p.display().to_string(),
                passes: progress.as_ref().map(|x| x.passes()),
                sampler: progress.as_ref().map(|x| x.sampler.clone()),
                rmse_estimate: progress.and_then(|x| x.rmse_estimate),
            })
        }
        None => None,
    };
    let ctx = SummaryContext {
        scene: scene.name().to_string(),
        resolution,
        budget: args.budget,
        checkpoints: args.checkpoints,
        seed: args.seed,
        reference: reference_info,
        mask_pixels: mask.count(),
        command: args.regenerate_with.clone(),
    };
    let files = write_report(&args.out, &curves, &ctx)?;
    eprintln!(
        "  wrote {}, {} and {} plots",
        files.csv.display(),
        files.summary.display(),
        files.plots.len()
    );
    let failed: Vec<String> = curves
        .iter()
        .filter(|c| c.failed())
        .map(|c| c.method.label())
        .collect();
    if failed.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "radiant: FAILURE: NaN/Inf in {} (see {})",
            failed.join(", "),
            files.summary.display()
        );
        Ok(ExitCode::FAILURE)
    }
}
