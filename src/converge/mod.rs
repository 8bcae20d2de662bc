//! Error against run time: convergence curves of estimators and samplers against a reference.
//!
//! `radiant converge` renders one progressive run per method (integrator:sampler), takes
//! snapshots of the film at doubling render times B/64, …, B/2, B, measures each against a
//! reference ([`metrics`]: RMSE, RMSE outside the directly seen emitters, relMSE, mean signed and
//! maximum error), fits the log-log slope of every curve ([`fit`]), and writes a CSV, log-log
//! plots (SVG and PNG, both labelled) and a Markdown summary ([`report`], [`plot`]).
//! `radiant reference` renders the reference, resumably (the `reference` module).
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

use crate::error::Result;
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (the film module's temporary-name-and-rename writer).
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::film::write_atomically(path, |out| out.write_all(bytes).map_err(|e| e.to_string()))
}
