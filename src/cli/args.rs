//! Flags as the user types them.

use clap::{Parser, Subcommand, ValueEnum};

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
    Render(super::render::RenderArgs),
    /// Reproduce the sampling demonstrations as pictures with measured errors (figures.md).
    Figures(super::figures::FiguresArgs),
    /// List the scenes embedded in the binary.
    Scenes,
    /// Render a high-sample path-traced reference, resumably (chunks saved beside the EXR).
    Reference(super::reference::ReferenceArgs),
    /// Error against render time for several methods: CSV, log-log plots and a summary.
    Converge(super::converge::ConvergeArgs),
    /// Join the partial films of a split render (render --partial) into its EXR + PNG.
    Merge(super::merge::MergeArgs),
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
