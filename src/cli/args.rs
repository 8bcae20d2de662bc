//! Flags as the user types them.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// radiant: instant radiosity and path tracing on Embree, with quasi-Monte Carlo sampling.
#[derive(Parser, Debug)]
#[command(name = "radiant", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene to a linear OpenEXR image plus an sRGB PNG preview beside it.
    Render(RenderArgs),
    /// List the scenes embedded in the binary.
    Scenes,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene file (scene.toml), a folder holding one, or an embedded scene name [default: cornell-box].
    pub scene: Option<String>,
    /// Output EXR; the PNG preview is written beside it [default: <scene name>.exr].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Samples (passes) per pixel [default: the scene's, else 64].
    #[arg(long, conflicts_with = "time")]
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
    /// Estimator: path.
    #[arg(long)]
    pub integrator: Option<String>,
    /// Point set: see `--help` of the sampling layer (random, …).
    #[arg(long)]
    pub sampler: Option<String>,
    /// Cap on path vertices (biased; for debugging) [default: Russian roulette only].
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// How progress is shown on stderr.
    #[arg(long, value_enum, default_value_t = ProgressMode::Auto)]
    pub progress: ProgressMode,
}

/// Progress display.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ProgressMode {
    /// A bar on a terminal, plain lines otherwise.
    Auto,
    /// Always a bar.
    Bar,
    /// Plain lines (farm logs).
    Plain,
    /// Nothing until the summary.
    None,
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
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
