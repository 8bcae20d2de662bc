//! Numerical stability on the hostile scenes of `scenes/stiff/`: every output finite and
//! non-negative, every render finished, and the right answer where it is known.
//!
//! Each render is small (32² to 48², a few passes, few VPLs) so that the module stays well under
//! a minute on two loaded cores. Tolerances are 4σ, σ the standard error of the image mean from
//! the spread of the pass means (`util::measure`): a two-sided false alarm rate below 1e-4 per
//! channel for Gaussian pass means.

use crate::util::{assert_within, measure, radiant, scratch, text, Measured};
use glam::{DVec3, Vec3};
use radiant::integrator::{IntegratorKind, IrSettings};
use radiant::render::{render, RenderSettings, Silent};
use radiant::sampling::SamplerKind;
use radiant::scene::Scene;
use std::path::PathBuf;

/// The stiff scene `name`, loaded from disk.
fn stiff(name: &str) -> Scene {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/stiff")
        .join(name)
        .join("scene.toml");
    Scene::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Small, fast settings: `spp` passes at `res`², 8 light paths and 2 camera samples per pass.
fn small(kind: IntegratorKind, spp: u32, res: u32, seed: u64) -> RenderSettings {
    RenderSettings {
        integrator: kind,
        sampler: SamplerKind::Sobol,
        spp: Some(spp),
        seed,
        resolution: Some((res, res)),
        ir: IrSettings {
            vpl_paths: Some(8),
            samples_per_pass: Some(2),
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Renders and fails on any NaN, Inf or negative value, in the samples
/// (`RayCounts::invalid_samples`) or in the image (`Image::invalid_values`).
fn render_valid(what: &str, scene: &Scene, settings: &RenderSettings) -> Measured {
    let m = measure(scene, settings);
    assert_eq!(m.invalid, 0, "{what}: NaN, Inf or negative values");
    m
}

/// Both unbiased estimators (`ir`, `path`) on one stiff scene: valid output, and means that
/// agree within their combined standard error.
fn ir_and_path_agree(name: &str, spp: u32) {
    let scene = stiff(name);
    crate::util::assert_ir_agrees_with_path(
        name,
        &scene,
        &small(IntegratorKind::Ir, spp, 32, 1),
        &small(IntegratorKind::Path, spp, 32, 1),
    );
}

#[test]
fn light_almost_touching_a_wall_and_creases_agree_with_path_tracing() {
    ir_and_path_agree("light-near-wall", 32);
}

#[test]
fn tiny_bright_and_huge_dim_emitters_agree_with_path_tracing() {
    ir_and_path_agree("tiny-bright-emitter", 32);
}

/// Phong exponent 1e4 on every wall: the Phong lobes are chain lobes (sampled like mirrors,
/// never connected), so the default `ir` has no heavy tail left and agrees with the path tracer.
/// (With the lobe connected to VPLs, `--near-specular inf`, 1024 passes read 8 % low: the rare
/// huge terms of two needle lobes lining up had not been drawn yet.)
#[test]
fn glossy_walls_at_phong_1e4_agree_with_path_tracing() {
    ir_and_path_agree("glossy-walls", 64);
}

#[test]
fn degenerate_coincident_and_duplicated_triangles_agree_with_path_tracing() {
    ir_and_path_agree("degenerate-triangles", 32);
}

#[test]
fn grazing_camera_agrees_with_path_tracing() {
    ir_and_path_agree("camera-grazing", 32);
}

#[test]
fn point_lights_on_surfaces_stay_finite_and_agree_with_path_tracing() {
    ir_and_path_agree("light-on-surface", 128);
}

/// A light path leaving a point light that lies exactly on a surface must not hit that surface
/// at t = 0: such a hit left a surface VPL at the light itself, "reflecting" its whole emission
/// (ir was 1.067 ± 0.038 against the path tracer's 0.938 ± 0.002 before `Ray::leaving_point`).
#[test]
fn no_vpl_is_left_on_the_point_light_it_came_from() {
    use radiant::integrator::{Bounding, InstantRadiosity};
    use radiant::vpl::VplKind;
    let scene = stiff("light-on-surface");
    let settings = IrSettings {
        vpl_paths: Some(64),
        samples_per_pass: Some(1),
        ..Default::default()
    };
    let ir = InstantRadiosity::new(Bounding::Compensated, &settings, &scene, (32, 32)).unwrap();
    let sampler = radiant::sampling::Sampler::new(SamplerKind::Sobol, 1, (32, 32));
    let camera = radiant::camera::Camera::new(scene.camera(), 32, 32).unwrap();
    let lights: Vec<Vec3> = ir
        .prepare_pass(&scene, &sampler, &camera, 0)
        .vpls
        .iter()
        .filter(|v| matches!(v.kind, VplKind::Emitter { .. }))
        .map(|v| v.p)
        .collect();
    assert!(!lights.is_empty());
    for pass in 0..8 {
        for vpl in ir.prepare_pass(&scene, &sampler, &camera, pass).vpls {
            if matches!(vpl.kind, VplKind::Surface { .. }) {
                let d = lights
                    .iter()
                    .map(|l| l.distance(vpl.p))
                    .fold(f32::MAX, f32::min);
                assert!(
                    d > 1e-4,
                    "pass {pass}: surface VPL {} at {d:e} from a point light",
                    vpl.p
                );
            }
        }
    }
}

/// Inside a closed box of albedo ρ emitting L_e everywhere, L = L_e + ρ L, so L = L_e / (1 − ρ):
/// 10 at ρ = 0.99, reached only through paths of ~100 bounces that roulette must end.
#[test]
fn furnace_of_albedo_099_has_radiance_le_over_one_minus_rho() {
    let scene = stiff("furnace-albedo-099");
    for kind in [IntegratorKind::Ir, IntegratorKind::Path] {
        let m = render_valid(
            &format!("furnace 0.99 {kind:?}"),
            &scene,
            &small(kind, 8, 32, 2),
        );
        eprintln!("furnace 0.99 {kind:?}: {:.4} ± {:.2}", m.mean, m.std_error);
        assert_within(
            &format!("furnace 0.99 {kind:?}"),
            m.mean,
            DVec3::splat(0.1 / (1.0 - 0.99)),
            m.std_error,
            4.0,
        );
        // Roulette, not the safety depth, ends the paths (light paths included), up to the
        // cap's own rate (see `safety_cap_allowance`).
        let out = render(&scene, &small(kind, 2, 16, 2), &mut Silent).unwrap();
        assert!(
            out.stats.rays.capped_paths <= safety_cap_allowance("furnace-albedo-099"),
            "furnace 0.99 {kind:?}: {} capped",
            out.stats.rays.capped_paths
        );
    }
}

/// Albedo 0: nothing is reflected, every pixel sees exactly L_e = 0.5 (no noise at all).
#[test]
fn furnace_of_albedo_0_shows_exactly_the_emission() {
    let scene = stiff("furnace-albedo-0");
    for kind in IntegratorKind::ALL.iter().copied() {
        let m = render_valid(
            &format!("furnace 0 {kind:?}"),
            &scene,
            &small(kind, 2, 32, 3),
        );
        for p in m.image.pixels() {
            assert_eq!(*p, Vec3::splat(0.5), "furnace 0 {kind:?}");
        }
    }
}

/// A camera inside a closed cube that no light enters: the image is exactly black, for every
/// estimator (a leak through an offset or an edge would show as light).
#[test]
fn camera_inside_a_closed_object_sees_black() {
    let scene = stiff("camera-inside");
    for kind in IntegratorKind::ALL.iter().copied() {
        let m = render_valid(&format!("inside {kind:?}"), &scene, &small(kind, 4, 32, 4));
        let brightest = m
            .image
            .pixels()
            .iter()
            .map(|p| p.max_element())
            .fold(0.0, f32::max);
        assert_eq!(brightest, 0.0, "camera inside the cube, {kind:?}");
    }
}

/// The Cornell box scaled by 1e-4 and 1e5 and moved to (1e6, 1e6, 1e6) in scene.toml renders
/// the same image as the original: the same mean within the standard error, and, with the same
/// seed, images far closer to the original than two seeds are to each other. The translated box
/// needs the re-centring of `Scene::new` (see `scene::recentring_origin`).
#[test]
fn scaled_and_translated_cornell_boxes_give_the_original_image() {
    let settings = |seed| RenderSettings {
        ir: IrSettings::default(),
        ..small(IntegratorKind::Ir, 8, 48, seed)
    };
    let original = Scene::embedded("cornell-box").unwrap();
    let base = render_valid("cornell", &original, &settings(5));
    let noise = base
        .image
        .rmse(&measure(&original, &settings(6)).image)
        .unwrap();
    for name in [
        "cornell-scaled-1e-4",
        "cornell-scaled-1e5",
        "cornell-translated-1e6",
    ] {
        let m = render_valid(name, &stiff(name), &settings(5));
        let sigma = (base.std_error * base.std_error + m.std_error * m.std_error).map(f64::sqrt);
        assert_within(name, m.mean, base.mean, sigma, 4.0);
        let d = m.image.rmse(&base.image).unwrap();
        eprintln!("{name}: rmse to the original {d:.2e}, seed-to-seed {noise:.2e}");
        // Same seed, same paths up to rounding: 0.3 % of the noise is measured (vertex rounding
        // at 1e6 included). Without re-centring at load, the translated box was at 23 %
        // (ray offsets of 256 ULPs = 16 mm at 1e6 leak light through the corners).
        assert!(
            d < 0.02 * noise,
            "{name}: rmse {d:.2e} vs seed-to-seed noise {noise:.2e}"
        );
    }
}

/// b → 0 (every VPL contribution bounded to nothing, all light through residual rays) and
/// b → ∞ (no bounding, no residual rays) are both unbiased: valid output, and the mean of the
/// path tracer on the crease scene.
#[test]
fn bounds_toward_zero_and_infinity_stay_finite_and_unbiased() {
    let scene = stiff("light-near-wall");
    let path = render_valid("path", &scene, &small(IntegratorKind::Path, 32, 32, 7));
    for bound in [1e-30f32, f32::INFINITY] {
        let mut s = small(IntegratorKind::Ir, 32, 32, 7);
        s.ir.bound = Some(bound);
        let m = render_valid(&format!("b = {bound}"), &scene, &s);
        let sigma = (m.std_error * m.std_error + path.std_error * path.std_error).map(f64::sqrt);
        eprintln!("b = {bound:e}: {:.5} ± {:.2}", m.mean, m.std_error);
        assert_within(&format!("b = {bound:e}"), m.mean, path.mean, sigma, 4.0);
    }
}

/// `--bound inf` is accepted on the command line and renders (no residual rays).
#[test]
fn bound_inf_is_accepted_on_the_command_line() {
    let dir = scratch("stability-bound-inf");
    let out = radiant()
        .args(["render", "cornell-box", "--bound", "inf", "--spp", "1"])
        .args(["--resolution", "16x16", "-o"])
        .arg(dir.join("inf.exr"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("b = inf"), "{}", text(&out));
    assert!(text(&out).contains("fireflies: 0"), "{}", text(&out));
}

/// The firefly count finds the G → ∞ splotches of unbounded VPLs next to a light almost
/// touching a wall, and none in a noise-free image.
#[test]
fn fireflies_are_counted_where_unbounded_vpls_spike_and_not_elsewhere() {
    // Few VPLs, one camera sample per pass: a VPL landing in a crease lights its pixels
    // unaveraged. Deterministic (fixed seed); 32 passes make such a pass certain here.
    let mut s = small(IntegratorKind::IrUnbounded, 32, 32, 8);
    s.sampler = SamplerKind::Random;
    s.ir = IrSettings {
        vpl_paths: Some(4),
        samples_per_pass: Some(1),
        ..Default::default()
    };
    let spiky = render(&stiff("light-near-wall"), &s, &mut Silent).unwrap();
    let flat = render(&stiff("furnace-albedo-0"), &s, &mut Silent).unwrap();
    eprintln!(
        "fireflies: unbounded near the wall {} (max {} per pass), furnace 0: {}",
        spiky.stats.fireflies, spiky.stats.max_pass_fireflies, flat.stats.fireflies
    );
    assert!(spiky.stats.fireflies > 0);
    assert!(spiky.stats.max_pass_fireflies <= spiky.stats.fireflies);
    assert_eq!(flat.stats.fireflies, 0);
}

/// Every stiff scene, every integrator (the biased and raw VPL variants too), 2 passes: no NaN,
/// Inf or negative value, no path cut by the safety depth.
#[test]
fn every_stiff_scene_is_valid_with_every_integrator() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/stiff");
    let mut names: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("scene.toml").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(names.len() >= 12, "{names:?}");
    for name in &names {
        let scene = stiff(name);
        for kind in IntegratorKind::ALL.iter().copied() {
            let out = render(&scene, &small(kind, 2, 32, 9), &mut Silent).unwrap();
            let image = out.film.mean();
            let what = format!("{name} {}", kind.name());
            assert_eq!(out.stats.rays.invalid_samples, 0, "{what}: invalid samples");
            assert_eq!(image.invalid_values(), 0, "{what}: invalid pixels");
            assert!(
                out.stats.rays.capped_paths <= safety_cap_allowance(name),
                "{what}: {} capped paths",
                out.stats.rays.capped_paths
            );
        }
    }
}

/// Paths the 1024-vertex safety cap may cut in one of these small renders. Roulette keeps a path
/// with probability ≤ max albedo per vertex, from the third on: at ρ = 0.99 a path outlives the
/// cap with probability 0.99^1021 ≈ 3.5e-5, so a 32² render of 2 passes (2048 camera paths, plus
/// light and residual paths) expects about 0.1 cut paths; P(≥ 3) < 1e-3 (Poisson). The cut
/// loses at most that fraction of the furnace's L (a relative bias below 1e-4, far below σ).
/// Every other stiff scene has albedo ≤ 0.95, where 0.95^1021 < 1e-22: none may be cut.
fn safety_cap_allowance(scene: &str) -> u64 {
    if scene == "furnace-albedo-099" {
        2
    } else {
        0
    }
}
