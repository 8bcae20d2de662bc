//! `radiant figures`: the sampling demonstrations as PNG/SVG pictures and `figures.md` with
//! every measured error (see `radiant::figures`).

use clap::Args;
use radiant::Result;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct FiguresArgs {
    /// Folder for the pictures and figures.md (created if missing).
    #[arg(long, default_value = "figures")]
    pub out: PathBuf,
}

pub fn figures_command(args: FiguresArgs) -> Result<ExitCode> {
    let start = Instant::now();
    let md = radiant::figures::write_all(&args.out, &mut |stage| {
        eprintln!("[{:6.1} s] {stage}", start.elapsed().as_secs_f64());
    })?;
    println!("{md}");
    eprintln!(
        "wrote {} in {:.1} s",
        args.out.join("figures.md").display(),
        start.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}
