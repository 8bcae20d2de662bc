//! Shared helpers: scenes built in code, renders with error bars, the CLI binary, oiiotool.

#![allow(dead_code)]

use glam::Vec3;
use radiant::film::Image;
use radiant::render::{render, RenderSettings, Silent};
use radiant::scene::{Scene, SceneDescription};
use std::path::PathBuf;
use std::process::{Command, Output};

/// A fresh, empty folder under target/test-output for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("test-output")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

/// The built `radiant` binary.
pub fn radiant() -> Command {
    Command::new(env!("CARGO_BIN_EXE_radiant"))
}

/// Runs `oiiotool` with `args`.
pub fn oiiotool(args: &[&str]) -> Output {
    Command::new("oiiotool")
        .args(args)
        .output()
        .expect("oiiotool runs (openimageio-tools is installed by scripts/deps)")
}

/// stdout + stderr of a finished process, as text.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The embedded Cornell box description, uniformly scaled by `scale` and then moved by
/// `translate` (camera included), so the image must not change.
pub fn cornell(scale: f32, translate: Vec3) -> SceneDescription {
    let mut d =
        radiant::scene::load::load_embedded("cornell-box").expect("embedded Cornell box loads");
    for p in &mut d.mesh.positions {
        *p = *p * scale + translate;
    }
    d.camera.eye = d.camera.eye * scale + translate;
    d.camera.target = d.camera.target * scale + translate;
    d
}

/// A render's mean image, per-channel image mean and its standard error.
pub struct Measured {
    pub image: Image,
    pub mean: glam::DVec3,
    pub std_error: glam::DVec3,
    pub invalid: u64,
}

/// Renders `scene` with `spp` passes and reports the image mean with its standard error, from the
/// spread of the passes (each pass is an independent estimate of the image).
pub fn measure(scene: &Scene, settings: &RenderSettings) -> Measured {
    let out = render(scene, settings, &mut Silent).expect("render succeeds");
    let image = out.film.mean();
    let mean = image.mean();
    let std_error = out.film.variance_of_image_mean().map(f64::sqrt);
    Measured {
        invalid: out.stats.rays.invalid_samples + image.invalid_values() as u64,
        image,
        mean,
        std_error,
    }
}

/// Asserts |a − b| ≤ k·σ per channel, with a message naming both.
pub fn assert_within(
    what: &str,
    got: glam::DVec3,
    expected: glam::DVec3,
    sigma: glam::DVec3,
    k: f64,
) {
    for c in 0..3 {
        let d = (got[c] - expected[c]).abs();
        assert!(
            d <= k * sigma[c],
            "{what}: channel {c}: got {:.6}, expected {:.6}, |diff| {:.2e} > {k}·σ = {:.2e}",
            got[c],
            expected[c],
            d,
            k * sigma[c]
        );
    }
}
