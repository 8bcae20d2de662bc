//! Error against run time: convergence curves of estimators and samplers against a reference.
//!
//! `radiant converge` renders one progressive run per method (integrator:sampler), takes
//! snapshots of the film at doubling render times B/64, …, B/2, B, measures each against a
//! reference ([`metrics`]: RMSE, RMSE outside the directly seen emitters, relMSE, mean signed and
//! maximum error), fits the log-log slope of every curve ([`fit`]), and writes a CSV, log-log
//! plots (SVG with labels, PNG without text) and a Markdown summary ([`report`], [`plot`]).
//! `radiant reference` renders the reference, resumably ([`reference`]).
//!
//! Decisions:
//! - one run per method with snapshots, not one render per checkpoint: the curve is the one a user
//!   watching a progressive render sees, and the whole budget is spent once per method;
//! - time is wall-clock render time (scene loading excluded; snapshot evaluation measured and
//!   subtracted), because equal time, not equal samples, is the question between estimators of
//!   different cost per sample;
//! - NaN/Inf never enter an average: a snapshot holding one is a failure, reported as such;
//! - without a reference, the film's pass variance stands in, marked as an estimate
//!   (see [`metrics::estimate_from_film`] for its limits).
//!
//! Left out deliberately: several seeds per method (error bars on the curves), which would
//! multiply the cost; the equal-time ratios and slopes carry the run-to-run noise of one run.

pub mod fit;
pub mod mask;
pub mod metrics;
pub mod plot;
pub mod reference;
pub mod report;
pub mod run;

pub use mask::EmitterMask;
pub use metrics::{compare, estimate_from_film, ErrorMetrics, ErrorSource};
pub use run::{
    checkpoint_times, run_method, ConvergeSettings, Curve, Method, Metric, Snapshot, Target,
};

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` through a temporary file in the same folder renamed into place, so a
/// report or progress file is never seen half written.
///
/// # Errors
/// The folder does not exist or the file cannot be written.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| Error::Settings(format!("{} is not a file name", path.display())))?;
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp).map_err(|e| Error::io(path, "cannot create", e))?;
        f.write_all(bytes)
            .and_then(|_| f.sync_all())
            .map_err(|e| Error::io(path, "cannot write", e))?;
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, "cannot rename into place", e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
