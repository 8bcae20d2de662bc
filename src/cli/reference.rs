//! `radiant reference`: a high-sample path-traced reference, saved chunk by chunk and resumed
//! when run again (see `radiant::converge::reference`).

use super::args::ProgressMode;
use super::progress;
use super::render::open_scene;
use super::render::parse_resolution;
use clap::Args;
use radiant::converge::reference::{
    progress_path, render_reference, ReferenceJob, DEFAULT_CHUNK_PASSES, REFERENCE_SEED,
};
use radiant::integrator::IntegratorKind;
use radiant::sampling::SamplerKind;
use radiant::{Error, Result};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct ReferenceArgs {
    /// Scene file (scene.toml), a folder holding one, or an embedded scene name [default: cornell-box].
    pub scene: Option<String>,
    /// Samples (passes) per pixel in total.
    #[arg(long)]
    pub spp: u64,
    /// Output EXR; progress is kept beside it (<name>.progress.toml and two half buffers)
    /// [default: <scene name>-reference.exr].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Film size, e.g. 64x64 [default: the scene's].
    #[arg(long, value_name = "WxH", value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Point set.
    #[arg(long, default_value = "sobol")]
    pub sampler: String,
    /// Passes per saved chunk.
    #[arg(long, default_value_t = DEFAULT_CHUNK_PASSES)]
    pub chunk: u32,
    /// Seed of chunk 0 (chunk c uses seed + c) [default: a constant distinct from render's 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Discard saved progress and start over.
    #[arg(long)]
    pub restart: bool,
    /// How progress is shown on stderr.
    #[arg(long, value_enum, default_value_t = ProgressMode::Auto)]
    pub progress: ProgressMode,
}

pub fn reference_command(args: ReferenceArgs) -> Result<ExitCode> {
    let scene = open_scene(args.scene.as_deref())?;
    let sampler = SamplerKind::from_name(&args.sampler).ok_or_else(|| {
        Error::Settings(format!(
            "unknown sampler \"{}\"; expected one of: {}",
            args.sampler,
            SamplerKind::ALL
                .iter()
                .map(|k| k.name())
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })?;
    if let Some((w, h)) = args.resolution {
        radiant::scene::load::validate_resolution(w, h)?;
    }
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}-reference.exr", scene.name())));
    let job = ReferenceJob {
        integrator: IntegratorKind::Path,
        sampler,
        seed: args.seed.unwrap_or(REFERENCE_SEED),
        passes: args.spp,
        chunk_passes: args.chunk,
        resolution: args.resolution,
        threads: args.threads,
        restart: args.restart,
    };
    let quiet = args.progress == ProgressMode::None;
    let mut display = progress::Reporter::new(args.progress, None);
    let p = render_reference(&scene, &job, &output, &mut display, &mut |p| {
        if !quiet {
            eprintln!(
                "radiant: reference chunk {} saved: {}/{} spp, {:.1} s{}",
                p.chunks_done,
                p.passes(),
                p.target_passes,
                p.seconds,
                p.rmse_estimate
                    .map(|e| format!(", estimated RMSE {e:.3e}"))
                    .unwrap_or_default()
            );
        }
    })?;
    display.finish();
    eprintln!(
        "radiant: reference of {} ({}x{}) with path/{}: {} spp in {} chunks, {:.1} s of rendering, {:.2} Mrays/s",
        p.scene,
        p.width,
        p.height,
        p.sampler,
        p.passes(),
        p.chunks_done,
        p.seconds,
        if p.seconds > 0.0 {
            p.rays as f64 / p.seconds * 1e-6
        } else {
            0.0
        }
    );
    match p.rmse_estimate {
        Some(e) => eprintln!("  estimated RMSE of the reference (from its two halves): {e:.3e}"),
        None => eprintln!("  its error is not estimated (needs at least two chunks)"),
    }
    eprintln!(
        "  wrote {} (progress: {})",
        output.display(),
        progress_path(&output).display()
    );
    Ok(ExitCode::SUCCESS)
}
