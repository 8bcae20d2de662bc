//! radiant's integration tests: one binary (ripgrep's layout), one module per concern.

mod util;

/// Closed-form scenes: white furnace, irradiance under a large emitter.
mod analytic;
/// The command line: outputs, exit codes, messages, determinism, oiiotool checks.
mod cli;
/// `radiant reference` / `radiant converge`, and the RMSE against oiiotool.
mod converge;
/// The Cornell box: agreement with an independent renderer, scale invariance.
mod cornell;
/// Instant radiosity: agreement, convergence, bounding and compensation.
mod instant_radiosity;
/// Hostile scenes (scenes/stiff): no NaN, Inf or negative value, and known answers.
mod stability;
