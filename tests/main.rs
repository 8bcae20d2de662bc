//! radiant's integration tests: one binary (ripgrep's layout), one module per concern.

mod util;

/// Closed-form scenes: white furnace, irradiance under a large emitter.
mod analytic;
/// Bad input through the real binary: the corpus, bad paths, absurd numbers, memory.
mod bad_input;
/// The command line: outputs, exit codes, messages, determinism, oiiotool checks.
mod cli;
/// `radiant reference` / `radiant converge`, and the RMSE against oiiotool.
mod converge;
/// The Cornell box: agreement with an independent renderer, scale invariance.
mod cornell;
/// The malformed-input corpus table (shared with the loader's unit test).
mod corpus;
/// Checkpoint, kill -9 and resume; SIGINT/SIGTERM.
mod faults;
/// Scenes as people have them: textured OBJ/MTL and glTF 2.0.
mod formats;
/// Instant radiosity: agreement, convergence, bounding and compensation.
mod instant_radiosity;
/// The render farm: a single-node Slurm, an array of part renders, the merge.
mod slurm;
/// Split renders: parts of pass ranges merge bitwise; the merge's refusals.
mod split;
/// Hostile scenes (scenes/stiff): no NaN, Inf or negative value, and known answers.
mod stability;
