//! Command-line front end: arguments (clap) to settings, progress on stderr, summary at the end.

mod args;
mod converge;
mod figures;
mod merge;
mod progress;
mod reference;
mod render;

use args::{Cli, Command};
use clap::Parser;
use radiant::Result;
use std::process::ExitCode;

/// Runs the command line; `Err` is printed by `main` without a backtrace.
pub fn run() -> Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Render(args) => render::render_command(args),
        Command::Figures(args) => figures::figures_command(args),
        Command::Reference(args) => reference::reference_command(args),
        Command::Converge(args) => converge::converge_command(args),
        Command::Merge(args) => merge::merge_command(args),
        Command::Scenes => {
            for name in radiant::scene::load::embedded_names() {
                println!("{name}");
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
