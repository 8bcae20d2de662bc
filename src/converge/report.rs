//! The written report of a convergence run: CSV, plots, Markdown summary.
//!
//! Files in the output folder:
//! - `convergence.csv`: one row per snapshot, columns [`CSV_COLUMNS`]; numbers in Rust's
//!   shortest round-trip form, NaN written as `NaN`, a missing value (no reference) left empty;
//! - `rmse.svg/png`, `rmse_no_emitter.svg/png`, `rel_mse.svg/png`: log-log plots ([`super::plot`]);
//! - `summary.md`: the setting, failures, final errors, fitted slopes, equal-time error ratios
//!   against the first method, and the time each method takes to reach the first method's final
//!   error (interpolated on the log-log curve; "not reached" when it does not get there).

use super::fit::{error_at, fit_power_law, time_to_reach, Reached};
use super::run::{checkpoint_times, Curve, Metric};
use super::{plot, write_file};
use crate::error::Result;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The CSV header, in order.
pub const CSV_COLUMNS: [&str; 12] = [
    "method",
    "integrator",
    "sampler",
    "seconds",
    "passes",
    "rays",
    "rmse",
    "rmse_no_emitter",
    "rel_mse",
    "mean_signed_error",
    "max_error",
    "error_source",
];

/// Plot size in pixels (SVG user units and PNG pixels).
pub const PLOT_SIZE: (u32, u32) = (800, 560);

fn number(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else {
        format!("{v}")
    }
}

fn optional(v: Option<f64>) -> String {
    v.map(number).unwrap_or_default()
}

/// The CSV text of `curves`.
pub fn csv(curves: &[Curve]) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    for c in curves {
        for s in &c.snapshots {
            let m = &s.metrics;
            let row = [
                c.method.label(),
                c.method.integrator.name().into(),
                c.method.sampler.name().into(),
                number(s.seconds),
                s.passes.to_string(),
                s.rays.to_string(),
                number(m.rmse),
                number(m.rmse_no_emitter),
                number(m.rel_mse),
                optional(m.mean_signed_error),
                optional(m.max_error),
                m.source.name().into(),
            ];
            out.push_str(&row.join(","));
            out.push('\n');
        }
    }
    out
}

/// What the summary says about the setting.
#[derive(Clone, Debug, Default)]
pub struct SummaryContext {
    /// Scene name.
    pub scene: String,
    /// Film size.
    pub resolution: (u32, u32),
    /// Render budget per method, seconds.
    pub budget: f64,
    /// Checkpoints per run.
    pub checkpoints: u32,
    /// Seed of the runs.
    pub seed: u64,
    /// The reference: path, passes and its own estimated RMSE when known; `None` = no reference.
    pub reference: Option<ReferenceInfo>,
    /// Emitter pixels of the mask (grown by one).
    pub mask_pixels: usize,
    /// The command that regenerates the report, if any.
    pub command: Option<String>,
}

/// The reference as the summary describes it.
#[derive(Clone, Debug, Default)]
pub struct ReferenceInfo {
    /// Where it was read from.
    pub path: String,
    /// Passes, when its progress file says.
    pub passes: Option<u64>,
    /// Sampler, when its progress file says.
    pub sampler: Option<String>,
    /// Its estimated RMSE, when its progress file says.
    pub rmse_estimate: Option<f64>,
}

fn sci(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3e}")
    } else {
        number(v)
    }
}

/// The Markdown summary of `curves`.
pub fn summary(curves: &[Curve], ctx: &SummaryContext) -> String {
    let mut s = String::new();
    let (w, h) = ctx.resolution;
    let _ = writeln!(s, "# Convergence: {} at {w}×{h}\n", ctx.scene);
    if let Some(cmd) = &ctx.command {
        let _ = writeln!(s, "Regenerate with `{cmd}`.\n");
    }
    let threads = curves.first().map(|c| c.threads).unwrap_or(0);
    let _ = writeln!(
        s,
        "Each method renders one progressive run of {} s of render time on {threads} threads \
         (seed {}), with snapshots at {} doubling checkpoints from {} s to {} s. Time is the \
         wall-clock time of the render loop: scene loading and BVH build are excluded, and the \
         time spent evaluating snapshots is measured and subtracted. A snapshot lands at the end \
         of the batch of passes that crosses its checkpoint, so its measured time is a little \
         later than the nominal one; all numbers below use the measured times. Rays per \
         snapshot are the run's total scaled by the snapshot's share of passes.\n",
        ctx.budget,
        ctx.seed,
        ctx.checkpoints,
        sci(ctx.budget / 2f64.powi(ctx.checkpoints.saturating_sub(1) as i32)),
        ctx.budget
    );
    match &ctx.reference {
        Some(r) => {
            let _ = write!(s, "Errors are measured against the reference `{}`", r.path);
            if let (Some(p), Some(smp)) = (r.passes, &r.sampler) {
                let _ = write!(s, " ({p} passes, path:{smp})");
            }
            let _ = writeln!(s, ".");
            match r.rmse_estimate {
                Some(e) => {
                    let _ = writeln!(
                        s,
                        "Its own RMSE, estimated from its two independent halves, is {}: \
                         measured RMSEs near that floor are dominated by the reference, not by \
                         the method (measured MSE ≈ method MSE + reference MSE).\n",
                        sci(e)
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "Its own error is unknown (no progress file beside it).\n"
                    );
                }
            }
        }
        None => {
            let _ = writeln!(
                s,
                "**No reference was given.** The errors below are the film's own variance of the \
                 mean over passes, an estimate of the MSE of an unbiased estimator that treats \
                 passes as independent: it overstates the error of quasi-Monte Carlo samplers and \
                 cannot see bias. Mean signed and maximum errors need a reference.\n"
            );
        }
    }
    let _ = writeln!(
        s,
        "Metrics: RMSE over all channel values (what `oiiotool --diff` prints as RMS error); \
         RMSE over the pixels that do not see an emitter directly ({} pixels masked: first camera \
         hit emissive at any of 3×3 sub-pixel positions, grown by one pixel); relMSE = \
         mean((img − ref)² / (ref² + 0.01)).\n",
        ctx.mask_pixels
    );

    // Failures first: they invalidate what follows for that method.
    let _ = writeln!(s, "## Failures\n");
    let mut any = false;
    for c in curves {
        for snap in c.snapshots.iter().filter(|x| x.metrics.is_failure()) {
            any = true;
            let _ = writeln!(
                s,
                "- **FAILURE** {}: {} NaN/Inf channel values at {:.3} s ({} passes)",
                c.method.label(),
                snap.metrics.non_finite,
                snap.seconds,
                snap.passes
            );
        }
        if c.invalid_samples > 0 {
            any = true;
            let _ = writeln!(
                s,
                "- **FAILURE** {}: the render loop counted {} NaN/Inf/negative samples",
                c.method.label(),
                c.invalid_samples
            );
        }
    }
    if !any {
        let _ = writeln!(s, "None: no snapshot holds NaN or Inf.");
    }

    let _ = writeln!(s, "\n## Final snapshot\n");
    let _ = writeln!(
        s,
        "| method | seconds | passes | Mrays/s | RMSE | RMSE no emitter | relMSE | mean signed error | max error | fireflies | mean error / s.e. |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for c in curves {
        if let Some(last) = c.snapshots.last() {
            let m = &last.metrics;
            let _ = writeln!(
                s,
                "| {} | {:.2} | {} | {:.2} | {} | {} | {} | {} | {} | {} | {} |",
                c.method.label(),
                last.seconds,
                last.passes,
                if c.seconds > 0.0 {
                    c.rays as f64 / c.seconds * 1e-6
                } else {
                    0.0
                },
                sci(m.rmse),
                sci(m.rmse_no_emitter),
                sci(m.rel_mse),
                m.mean_signed_error.map(sci).unwrap_or_else(|| "–".into()),
                m.max_error.map(sci).unwrap_or_else(|| "–".into()),
                c.fireflies,
                c.mean_z.map_or("–".into(), |z| format!("{z:.2}")),
            );
        }
    }

    let _ = writeln!(
        s,
        "\n## Fitted log-log slopes\n\nLeast-squares slope of ln(error) against ln(seconds) over \
         all snapshots (Monte Carlo: −0.5 for RMSE, −1 for relMSE).\n"
    );
    let _ = writeln!(s, "| method | RMSE | RMSE no emitter | relMSE |");
    let _ = writeln!(s, "|---|---:|---:|---:|");
    for c in curves {
        let cells: Vec<String> = Metric::ALL
            .iter()
            .map(|&m| match fit_power_law(&c.points(m)) {
                Some(f) => format!("{:.3}", f.slope),
                None => "–".into(),
            })
            .collect();
        let _ = writeln!(s, "| {} | {} |", c.method.label(), cells.join(" | "));
    }

    if let Some(first) = curves.first() {
        let times = checkpoint_times(ctx.budget, ctx.checkpoints);
        let _ = writeln!(
            s,
            "\n## Equal-time error ratios against {}\n\nerror(method) / error({}) at the \
             nominal checkpoint times, each curve interpolated as a power law between its \
             snapshots (– where a curve has no snapshot on both sides). Below 1: better than {}.",
            first.method.label(),
            first.method.label(),
            first.method.label()
        );
        for metric in Metric::ALL {
            let _ = writeln!(s, "\n{}:\n", metric.title());
            let header: Vec<String> = times.iter().map(|t| format!("{t:.3} s")).collect();
            let _ = writeln!(s, "| method | {} |", header.join(" | "));
            let _ = writeln!(s, "|---|{}", "---:|".repeat(times.len()));
            let base = first.points(metric);
            for c in curves.iter().skip(1) {
                let pts = c.points(metric);
                let cells: Vec<String> = times
                    .iter()
                    .map(|&t| match (error_at(&pts, t), error_at(&base, t)) {
                        (Some(a), Some(b)) if b > 0.0 => format!("{:.3}", a / b),
                        _ => "–".into(),
                    })
                    .collect();
                let _ = writeln!(s, "| {} | {} |", c.method.label(), cells.join(" | "));
            }
        }

        let _ = writeln!(
            s,
            "\n## Time to reach {}'s final error\n\nThe target is {}'s error at its last \
             snapshot; each curve is interpolated as a power law between the snapshots around \
             the crossing. Speed-up = {}'s time / the method's time.\n",
            first.method.label(),
            first.method.label(),
            first.method.label()
        );
        let _ = writeln!(s, "| metric | target | method | time | speed-up |");
        let _ = writeln!(s, "|---|---:|---|---:|---:|");
        for metric in Metric::ALL {
            let Some(target) = first.snapshots.last().map(|x| metric.of(&x.metrics)) else {
                continue;
            };
            let base = time_to_reach(&first.points(metric), target);
            for c in curves {
                let reached = time_to_reach(&c.points(metric), target);
                let (time, speedup) = match (reached, base) {
                    (Reached::At(t), Reached::At(b)) => {
                        (format!("{t:.3} s"), format!("{:.2}", b / t))
                    }
                    (Reached::Before(t), Reached::At(b)) => {
                        (format!("before {t:.3} s"), format!("> {:.2}", b / t))
                    }
                    (Reached::At(t), _) => (format!("{t:.3} s"), "–".into()),
                    (Reached::Before(t), _) => (format!("before {t:.3} s"), "–".into()),
                    (Reached::Not, _) => ("not reached".into(), "–".into()),
                };
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {time} | {speedup} |",
                    metric.name(),
                    sci(target),
                    c.method.label()
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "\n## Files\n\n`convergence.csv` (every snapshot), plots `rmse`, `rmse_no_emitter`, \
         `rel_mse` as `.svg` (labelled; legend in method order) and `.png` (same figure without \
         text: no font engine in this build)."
    );
    s
}

/// The files a report consists of.
#[derive(Clone, Debug)]
pub struct ReportFiles {
    /// The CSV.
    pub csv: PathBuf,
    /// The Markdown summary.
    pub summary: PathBuf,
    /// Plots (SVG and PNG per metric).
    pub plots: Vec<PathBuf>,
}

/// Writes the CSV, the plots and the summary of `curves` into `dir` (created if missing).
///
/// # Errors
/// The folder cannot be created or a file cannot be written.
pub fn write_report(dir: &Path, curves: &[Curve], ctx: &SummaryContext) -> Result<ReportFiles> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, "cannot create", e))?;
    let csv_path = dir.join("convergence.csv");
    write_file(&csv_path, csv(curves).as_bytes())?;
    let mut plots = Vec::new();
    for metric in Metric::ALL {
        let svg_path = dir.join(format!("{}.svg", metric.name()));
        write_file(&svg_path, plot::svg(curves, metric, PLOT_SIZE)?.as_bytes())?;
        let png_path = dir.join(format!("{}.png", metric.name()));
        write_file(&png_path, &plot::png(curves, metric, PLOT_SIZE)?)?;
        plots.push(svg_path);
        plots.push(png_path);
    }
    let summary_path = dir.join("summary.md");
    write_file(&summary_path, summary(curves, ctx).as_bytes())?;
    Ok(ReportFiles {
        csv: csv_path,
        summary: summary_path,
        plots,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::converge::metrics::{ErrorMetrics, ErrorSource};
    use crate::converge::run::{Method, Snapshot};

    /// Two synthetic curves: e = a·t^-0.5 and the second at half the error with slope −0.75.
    pub(crate) fn synthetic() -> Vec<Curve> {
        let make = |spec: &str, a: f64, slope: f64| Curve {
            method: Method::parse(spec).unwrap(),
            snapshots: (0..5)
                .map(|i| {
                    let t = 0.25 * 2f64.powi(i);
                    let e = a * t.powf(slope);
                    Snapshot {
                        seconds: t,
                        passes: 100 << i,
                        rays: 1000 << i,
                        metrics: ErrorMetrics {
                            rmse: e,
                            rmse_no_emitter: e / 2.0,
                            rel_mse: e * e,
                            mean_signed_error: Some(1e-4),
                            max_error: Some(10.0 * e),
                            non_finite: 0,
                            source: ErrorSource::Reference,
                        },
                    }
                })
                .collect(),
            seconds: 4.0,
            evaluation_seconds: 0.01,
            passes: 1600,
            rays: 16000,
            invalid_samples: 0,
            threads: 2,
            fireflies: 0,
            image: crate::film::Image::from_fn(1, 1, |_| glam::Vec3::ZERO),
            mean_z: Some(0.5),
        };
        vec![
            make("path:random", 0.1, -0.5),
            make("path:sobol", 0.05, -0.75),
        ]
    }

    #[test]
    fn csv_has_the_columns_and_one_row_per_snapshot_that_parse_back() {
        let curves = synthetic();
        let text = csv(&curves);
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), CSV_COLUMNS.join(","));
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 10);
        for (row, (c, s)) in rows.iter().zip(
            curves
                .iter()
                .flat_map(|c| c.snapshots.iter().map(move |s| (c, s))),
        ) {
            assert_eq!(row.len(), CSV_COLUMNS.len());
            assert_eq!(row[0], c.method.label());
            assert_eq!(row[1], "path");
            assert_eq!(row[3].parse::<f64>().unwrap(), s.seconds);
            assert_eq!(row[4].parse::<u64>().unwrap(), s.passes);
            assert_eq!(row[6].parse::<f64>().unwrap(), s.metrics.rmse);
            assert_eq!(row[8].parse::<f64>().unwrap(), s.metrics.rel_mse);
            assert_eq!(row[11], "reference");
        }
    }

    #[test]
    fn summary_reports_slopes_ratios_reach_times_and_failures() {
        let mut curves = synthetic();
        let ctx = SummaryContext {
            scene: "test".into(),
            resolution: (8, 8),
            budget: 4.0,
            checkpoints: 5,
            ..Default::default()
        };
        let s = summary(&curves, &ctx);
        assert!(
            s.contains("| path:sobol | -0.750 | -0.750 | -1.500 |"),
            "{s}"
        );
        assert!(
            s.contains("| path:random | -0.500 | -0.500 | -1.000 |"),
            "{s}"
        );
        // Equal time: 0.05·t^-0.75 / (0.1·t^-0.5) = 0.5·t^-0.25 at t = 0.25, 0.5, 1, 2, 4 s.
        assert!(
            s.contains("| path:sobol | 0.707 | 0.595 | 0.500 | 0.420 | 0.354 |"),
            "{s}"
        );
        assert!(s.contains("None: no snapshot holds NaN or Inf."));
        assert!(s.contains("No reference was given"));
        // A NaN snapshot is a failure line.
        curves[1].snapshots[2].metrics.rmse = f64::NAN;
        curves[1].snapshots[2].metrics.non_finite = 3;
        let s = summary(&curves, &ctx);
        assert!(s.contains("**FAILURE** path:sobol: 3 NaN/Inf"), "{s}");
        assert!(curves[1].failed());
    }

    #[test]
    fn time_to_reach_says_not_reached_honestly() {
        // The second method is worse everywhere: it never reaches the first one's final error.
        let mut curves = synthetic();
        curves.swap(0, 1);
        let ctx = SummaryContext {
            budget: 4.0,
            checkpoints: 5,
            ..Default::default()
        };
        let s = summary(&curves, &ctx);
        assert!(s.contains("| path:random | not reached | – |"), "{s}");
        assert!(s.contains("| path:sobol | 4.000 s | 1.00 |"), "{s}");
    }

    #[test]
    fn report_writes_every_file_and_the_images_decode() {
        let dir = std::env::temp_dir().join(format!("radiant-report-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let files = write_report(&dir, &synthetic(), &SummaryContext::default()).unwrap();
        assert!(files.csv.is_file() && files.summary.is_file());
        assert_eq!(files.plots.len(), 6);
        for p in &files.plots {
            let bytes = std::fs::read(p).unwrap();
            if p.extension().unwrap() == "svg" {
                let text = String::from_utf8(bytes).unwrap();
                assert!(
                    text.starts_with("<svg") && text.contains("path:sobol"),
                    "{p:?}"
                );
                assert!(text.contains("render time [s]"));
            } else {
                let decoder = ::png::Decoder::new(std::io::Cursor::new(bytes));
                let reader = decoder.read_info().unwrap();
                let info = reader.info();
                assert_eq!((info.width, info.height), PLOT_SIZE);
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
