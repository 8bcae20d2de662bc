//! `radiant merge`: join the partial films of a split render into its image.
//!
//! The library does the work ([`radiant::film::merge_parts`]): the parts must belong to one
//! render (refused naming the differing setting), no pass may be in two parts (every overlap is
//! named by range), and every pass of the render must be present unless `--allow-partial` (every
//! gap is named by range). The image is bitwise the one a single process renders of the same
//! passes; its header holds the true pass count and the pass ranges.

use super::render::check_image_path;
use clap::Args;
use radiant::film::{format_ranges, merge_parts, write_exr, write_png_preview};
use radiant::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Partial films of one render (`radiant render --partial`), in any order.
    #[arg(required = true, value_name = "PART")]
    pub parts: Vec<PathBuf>,
    /// Output EXR; the PNG preview is written beside it.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write the image even when passes are missing: it is then the image of the passes present,
    /// and its header's sample count says how many.
    #[arg(long)]
    pub allow_partial: bool,
}

pub fn merge_command(args: MergeArgs) -> Result<ExitCode> {
    check_image_path(&args.output)?;
    let merged = merge_parts(&args.parts, args.allow_partial)?;
    let image = merged.film.mean();
    let preview = args.output.with_extension("png");
    write_exr(&args.output, &image, &merged.metadata())?;
    write_png_preview(&preview, &image)?;

    for part in &merged.parts {
        eprintln!(
            "  {}: passes {} ({:.2} s)",
            part.path.display(),
            format_ranges(&part.ranges),
            part.seconds
        );
    }
    let total = if merged.total_known {
        format!("of {}", merged.expected.end)
    } else {
        "(the parts record no total: passes after the last part cannot be checked)".into()
    };
    eprintln!(
        "radiant: merged {} parts: {} passes {total}",
        merged.parts.len(),
        merged.film.passes()
    );
    if !merged.is_complete() {
        eprintln!(
            "  warning: incomplete (--allow-partial): passes {} are missing; the image holds {} passes",
            format_ranges(&merged.gaps),
            merged.film.passes()
        );
    }
    eprintln!(
        "  wrote {} and {}",
        args.output.display(),
        preview.display()
    );
    Ok(ExitCode::SUCCESS)
}
