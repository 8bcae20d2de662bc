//! Shared helpers: scenes built in code, renders with error bars, the CLI binary, oiiotool.

#![allow(dead_code)]

use glam::Vec3;
use radiant::film::{read_exr, Checkpoint, Image};
use radiant::render::{render, RenderSettings, Silent};
use radiant::scene::{Scene, SceneDescription};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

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

/// Per-channel image mean of an independent renderer's converged image (32768 spp, 256×256, full
/// global illumination) of the embedded Cornell box, given to four decimals. The image mean is
/// the film-plane average of radiance, so it holds at any resolution.
pub const INDEPENDENT_MEAN: [f64; 3] = [0.2144, 0.1498, 0.0619];

/// Pixels whose centre sees a point within `distance` of another surface: the corners and
/// creases where G → ∞. Found geometrically: from the first hit, 16 rays fan out just above the
/// surface's tangent plane; a hit closer than `distance` marks the pixel.
pub fn crease_mask(scene: &Scene, width: u32, height: u32, distance: f32) -> Vec<bool> {
    use radiant::geometry::{Frame, Ray};
    let camera = radiant::camera::Camera::new(scene.camera(), width, height).unwrap();
    let mut mask = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            let ray = camera.generate_ray(glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            let Some(hit) = scene.intersect(&ray) else {
                mask.push(false);
                continue;
            };
            let n = if hit.ng.dot(-ray.dir) > 0.0 {
                hit.ng
            } else {
                -hit.ng
            };
            let frame = Frame::from_normal(n);
            let near = (0..16).any(|k| {
                let phi = std::f32::consts::TAU * k as f32 / 16.0;
                let dir = frame.to_world(Vec3::new(phi.cos(), phi.sin(), 0.2).normalize());
                scene.occluded(&Ray::spawn_bounded(hit.p, hit.ng, dir, distance))
            });
            mask.push(near);
        }
    }
    mask
}

/// Mean of `image` over the pixels where `mask` is set.
pub fn masked_mean(image: &Image, mask: &[bool]) -> glam::DVec3 {
    let (sum, n) = image
        .pixels()
        .iter()
        .zip(mask)
        .filter(|(_, m)| **m)
        .fold((glam::DVec3::ZERO, 0usize), |(s, n), (p, _)| {
            (s + p.as_dvec3(), n + 1)
        });
    sum / n.max(1) as f64
}

/// The path-traced reference of the Cornell box at 64×64 (1024 spp, sobol), rendered once per
/// test run and shared by the tests that compare against it.
pub fn cornell_reference_64() -> &'static Measured {
    static REFERENCE: std::sync::OnceLock<Measured> = std::sync::OnceLock::new();
    REFERENCE.get_or_init(|| {
        let scene = Scene::embedded("cornell-box").unwrap();
        let settings = RenderSettings {
            integrator: radiant::integrator::IntegratorKind::Path,
            sampler: radiant::sampling::SamplerKind::Sobol,
            spp: Some(1024),
            seed: 1,
            resolution: Some((64, 64)),
            ..Default::default()
        };
        measure(&scene, &settings)
    })
}

/// Mean and standard error of a sample of independent estimates.
pub fn mean_and_std_error(values: &[glam::DVec3]) -> (glam::DVec3, glam::DVec3) {
    let n = values.len() as f64;
    let mean = values.iter().copied().sum::<glam::DVec3>() / n;
    let var = values
        .iter()
        .map(|v| (*v - mean) * (*v - mean))
        .sum::<glam::DVec3>()
        / (n - 1.0);
    (mean, (var / n).map(f64::sqrt))
}

/// Renders `scene` with `ir` and with `path` settings: no invalid value in either, and image means
/// that agree within 4 combined standard errors. Returns both measurements.
pub fn assert_ir_agrees_with_path(
    name: &str,
    scene: &Scene,
    ir: &RenderSettings,
    path: &RenderSettings,
) -> (Measured, Measured) {
    let ir_m = measure(scene, ir);
    let path_m = measure(scene, path);
    assert_eq!(
        ir_m.invalid + path_m.invalid,
        0,
        "{name}: NaN, Inf or negative values"
    );
    let sigma =
        (ir_m.std_error * ir_m.std_error + path_m.std_error * path_m.std_error).map(f64::sqrt);
    eprintln!(
        "{name}: ir {:?} ± {:?}, path {:?} ± {:?}",
        ir_m.mean, ir_m.std_error, path_m.mean, path_m.std_error
    );
    assert_within(
        &format!("{name}: ir vs path"),
        ir_m.mean,
        path_m.mean,
        sigma,
        4.0,
    );
    (ir_m, path_m)
}

/// A test path as text.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 test paths")
}

/// Waits until `child` has written a checkpoint holding at least one pass; returns its passes.
/// The deadline only guards against a hang; nothing is asserted about time.
pub fn wait_for_checkpoint(child: &mut Child, path: &Path) -> u64 {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if let Ok(c) = Checkpoint::read(path) {
            if c.film.passes() > 0 {
                return c.film.passes();
            }
        }
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the render ended ({status}) before its first checkpoint");
        }
        assert!(Instant::now() < deadline, "no checkpoint after 120 s");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// `oiiotool --diff` of two images at a zero threshold: its output, and whether they are equal.
pub fn oiiotool_diff_zero(a: &Path, b: &Path) -> (bool, Output) {
    let d = oiiotool(&["--fail", "0", "--failpercent", "0", "--diff", s(a), s(b)]);
    (d.status.success(), d)
}

/// The two EXRs hold the same pixels, bit for bit (read back, and by oiiotool at threshold 0).
pub fn assert_bitwise_equal(a: &Path, b: &Path) {
    assert_eq!(read_exr(a).unwrap(), read_exr(b).unwrap(), "{a:?} vs {b:?}");
    let (equal, d) = oiiotool_diff_zero(a, b);
    assert!(equal, "oiiotool --diff: {}", text(&d));
}

/// The pass count in an EXR header written by radiant (`radiant.passes`).
pub fn header_passes(exr: &Path) -> u64 {
    let info = oiiotool(&["--info", "-v", s(exr)]);
    let t = text(&info);
    let line = t
        .lines()
        .find(|l| l.trim_start().starts_with("radiant.passes:"))
        .unwrap_or_else(|| panic!("no radiant.passes in {t}"));
    line.split('"').nth(1).unwrap().parse().unwrap()
}
