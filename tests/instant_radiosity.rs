//! Instant radiosity against the path tracer and the independent renderer; what bounding costs
//! and what the residual rays give back.

use crate::util::{
    assert_within, cornell, cornell_reference_64, crease_mask, masked_mean, mean_and_std_error,
    measure, INDEPENDENT_MEAN,
};
use glam::{DVec3, Vec3};
use radiant::integrator::IntegratorKind;
use radiant::render::RenderSettings;
use radiant::sampling::SamplerKind;
use radiant::scene::Scene;

fn settings(
    integrator: IntegratorKind,
    sampler: SamplerKind,
    passes: u32,
    seed: u64,
    size: u32,
) -> RenderSettings {
    RenderSettings {
        integrator,
        sampler,
        spp: Some(passes),
        seed,
        resolution: Some((size, size)),
        ..Default::default()
    }
}

/// `ir` is unbiased: its image mean agrees with the independent renderer's within its own
/// standard error (from the spread of independent passes, pseudo-random sampler), and so does
/// `ir-unbounded`'s.
#[test]
fn ir_image_mean_agrees_with_independent_renderer() {
    let scene = Scene::embedded("cornell-box").unwrap();
    for kind in [IntegratorKind::Ir, IntegratorKind::IrUnbounded] {
        let m = measure(&scene, &settings(kind, SamplerKind::Random, 48, 5, 48));
        assert_eq!(m.invalid, 0);
        eprintln!("{kind:?}: mean {:?} ± {:?}", m.mean, m.std_error);
        assert_within(
            &format!("{kind:?} Cornell mean"),
            m.mean,
            DVec3::from_array(INDEPENDENT_MEAN),
            m.std_error,
            4.0,
        );
    }
}

/// Consistency, measured: the RMSE against the path-traced reference falls as passes (VPL sets
/// from the next indices of one Sobol' sequence) accumulate.
#[test]
fn ir_converges_to_the_path_tracer_as_passes_grow() {
    let reference = cornell_reference_64();
    let scene = Scene::embedded("cornell-box").unwrap();
    let mut points = Vec::new();
    for passes in [2u32, 8, 32] {
        let m = measure(
            &scene,
            &settings(IntegratorKind::Ir, SamplerKind::Sobol, passes, 1, 64),
        );
        assert_eq!(m.invalid, 0);
        let rmse = m.image.rmse(&reference.image).unwrap();
        eprintln!("ir {passes} passes: rmse {rmse:.5}");
        points.push(((passes as f64).ln(), rmse.ln()));
    }
    assert!(
        points.windows(2).all(|w| w[1].1 < w[0].1),
        "RMSE must fall with passes: {points:?}"
    );
    // Least-squares slope of log RMSE against log passes; Monte Carlo alone would give −0.5.
    let n = points.len() as f64;
    let (mx, my) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / points.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    eprintln!("ir log-log slope {slope:.3}");
    assert!(slope < -0.4, "slope {slope}");
}

/// The talk's point: bounding alone loses the energy of the weak singularity where surfaces meet;
/// the residual rays give it back. Measured over the crease pixels (first hit within 30 mm of
/// another surface) with independent seeds for the error bars.
#[test]
fn bounding_darkens_creases_and_residual_rays_restore_them() {
    let reference = cornell_reference_64();
    let scene = Scene::embedded("cornell-box").unwrap();
    let mask = crease_mask(&scene, 64, 64, 30.0);
    let count = mask.iter().filter(|m| **m).count();
    assert!(count > 300, "crease pixels: {count}");
    let truth = masked_mean(&reference.image, &mask);
    let crease_means = |kind| {
        let v: Vec<DVec3> = (0..6u64)
            .map(|seed| {
                masked_mean(
                    &measure(
                        &scene,
                        &settings(kind, SamplerKind::Random, 16, 100 + seed, 64),
                    )
                    .image,
                    &mask,
                )
            })
            .collect();
        mean_and_std_error(&v)
    };
    let (clamped, clamped_se) = crease_means(IntegratorKind::IrClamped);
    let (compensated, compensated_se) = crease_means(IntegratorKind::Ir);
    let missing = (truth - clamped) / truth * 100.0;
    eprintln!(
        "creases ({count} px): reference {truth:?}, ir-clamped {clamped:?} ± {clamped_se:?} ({missing:?} % missing), ir {compensated:?} ± {compensated_se:?}"
    );
    for c in 0..3 {
        // Clamped is darker by much more than its noise (t with 5 degrees of freedom: 4.5 is
        // p < 0.01 one-sided), and by at least 5 %.
        assert!(
            truth[c] - clamped[c] > 4.5 * clamped_se[c] && missing[c] > 5.0,
            "channel {c}: {missing:?} %"
        );
    }
    // The reference's own error is small beside ir's spread; 5 degrees of freedom: 4.5 σ.
    let sigma = (compensated_se * compensated_se + DVec3::splat(1e-4f64).powf(2.0)).map(f64::sqrt);
    assert_within("ir over the creases", compensated, truth, sigma, 4.5);
}

/// With mirrors, glass and glossy surfaces, `ir` still converges to the path tracer: the image
/// means agree within their combined standard error (caustic splats, specular gathering, glossy
/// VPLs all contribute).
#[test]
fn ir_agrees_with_path_tracer_on_specular_and_glossy_boxes() {
    for name in ["cornell-specular", "cornell-glossy"] {
        let scene = scene_named(name);
        crate::util::assert_ir_agrees_with_path(
            name,
            &scene,
            &settings(IntegratorKind::Ir, SamplerKind::Random, 48, 9, 48),
            &settings(IntegratorKind::Path, SamplerKind::Random, 256, 8, 48),
        );
    }
}

/// The automatic bound scales with the scene, so a scaled or moved box renders the same image
/// (same seed: the same paths up to rounding).
#[test]
fn ir_image_is_invariant_under_scaling() {
    let s = settings(IntegratorKind::Ir, SamplerKind::Sobol, 6, 3, 32);
    let base = measure(&Scene::new(cornell(1.0, Vec3::ZERO)).unwrap(), &s);
    let noise = base
        .image
        .rmse(
            &measure(
                &Scene::new(cornell(1.0, Vec3::ZERO)).unwrap(),
                &RenderSettings {
                    seed: 4,
                    ..s.clone()
                },
            )
            .image,
        )
        .unwrap();
    for (scale, translate) in [
        (1e-3f32, Vec3::ZERO),
        (1e5, Vec3::ZERO),
        (1.0, Vec3::new(-3e3, 2e3, 1e3)),
    ] {
        let m = measure(&Scene::new(cornell(scale, translate)).unwrap(), &s);
        assert_eq!(m.invalid, 0);
        let d = m.image.rmse(&base.image).unwrap();
        eprintln!("ir scale {scale}: rmse to unscaled {d:.5}, seed noise {noise:.5}");
        assert!(
            d < 0.25 * noise,
            "scale {scale} offset {translate}: {d} vs noise {noise}"
        );
    }
}

/// Light reaching camera-seen points through a mirror (caustics-mirror) and through glass
/// (caustics-glass) is estimated by light tracing alone, by camera gathering alone, and by their
/// MIS combination: the three image means agree within 4 combined standard errors, and the
/// combination's total per-pixel variance is below either strategy's alone. The VPL sums and
/// residual rays are the same samples under all three (same seed, same dimensions), so the
/// differences are the caustic strategies' own.
#[test]
fn caustic_strategies_agree_and_their_mis_combination_has_the_lowest_variance() {
    use radiant::render::{render, Silent};
    use radiant::vpl::CausticStrategy;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut failures = Vec::new();
    for name in ["caustics-mirror", "caustics-glass"] {
        let scene = Scene::load(&root.join(name)).unwrap();
        let runs: Vec<(CausticStrategy, DVec3, DVec3, f64)> = [
            CausticStrategy::Mis,
            CausticStrategy::LightTracing,
            CausticStrategy::Gathering,
        ]
        .into_iter()
        .map(|strategy| {
            let mut s = settings(IntegratorKind::Ir, SamplerKind::Random, 64, 3, 32);
            s.ir.caustics = Some(strategy);
            let out = render(&scene, &s, &mut Silent).unwrap();
            assert_eq!(out.stats.rays.invalid_samples, 0, "{name} {strategy:?}");
            let variance: f64 = out
                .film
                .variance_of_mean()
                .pixels()
                .iter()
                .map(|v| v.x as f64 + v.y as f64 + v.z as f64)
                .sum();
            let mean = out.film.mean().mean();
            let se = out.film.variance_of_image_mean().map(f64::sqrt);
            eprintln!(
                "{name} {strategy:?}: mean {mean:.5} ± {se:.5}, total variance {variance:.4e}"
            );
            (strategy, mean, se, variance)
        })
        .collect();
        let (_, mis_mean, mis_se, mis_var) = runs[0];
        for &(strategy, mean, se, var) in &runs[1..] {
            let sigma = (se * se + mis_se * mis_se).map(f64::sqrt);
            assert_within(
                &format!("{name}: {strategy:?} vs MIS"),
                mean,
                mis_mean,
                sigma,
                4.0,
            );
            if mis_var >= var {
                failures.push(format!(
                    "{name}: MIS variance {mis_var:.4e} not below {strategy:?}'s {var:.4e}"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The embedded Cornell box, or a scene of `scenes/` by its folder.
fn scene_named(name: &str) -> Scene {
    if name == "cornell-box" {
        Scene::embedded(name).unwrap()
    } else {
        Scene::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("scenes")
                .join(name),
        )
        .unwrap()
    }
}

/// Two `ir` renders of `scene` (64 passes, 32², pseudo-random sampler) that differ by `tweak`'s
/// setting a or b and by their seeds: asserts that their image means agree within 4 combined
/// standard errors (the spread of the passes) and returns the shadow rays of each.
fn same_mean_with(
    what: &str,
    scene: &Scene,
    tweak: impl Fn(&mut RenderSettings, bool),
) -> (u64, u64) {
    use radiant::render::{render, Silent};
    let run = |b: bool, seed: u64| {
        let mut s = settings(IntegratorKind::Ir, SamplerKind::Random, 64, seed, 32);
        tweak(&mut s, b);
        let out = render(scene, &s, &mut Silent).unwrap();
        let image = out.film.mean();
        assert_eq!(
            out.stats.rays.invalid_samples + image.invalid_values() as u64,
            0
        );
        let se = out.film.variance_of_image_mean().map(f64::sqrt);
        (image.mean(), se, out.stats.rays.shadow)
    };
    let (a, a_se, a_rays) = run(false, 21);
    let (b, b_se, b_rays) = run(true, 22);
    eprintln!(
        "{what}: {a:?} ± {a_se:?} ({a_rays} shadow rays) against {b:?} ± {b_se:?} ({b_rays})"
    );
    let sigma = (a_se * a_se + b_se * b_se).map(f64::sqrt);
    assert_within(what, b, a, sigma, 4.0);
    (a_rays, b_rays)
}

/// Shadow-ray culling (`--shadow-cull`) is unbiased and saves rays: at an aggressive threshold
/// (VPLs below 30 % of each receiver's VPL sum roulette their shadow rays), the Cornell box and
/// the glossy box trace far fewer shadow rays and their image means agree with the
/// every-ray render within 4 combined standard errors.
#[test]
fn shadow_ray_culling_traces_fewer_rays_and_keeps_the_mean() {
    for name in ["cornell-box", "cornell-glossy"] {
        let (all, culled) = same_mean_with(
            &format!("{name}: every ray vs culled"),
            &scene_named(name),
            |s, cull| s.ir.shadow_cull = Some(if cull { 0.3 } else { 0.0 }),
        );
        assert!(
            (culled as f64) < 0.6 * all as f64,
            "{name}: {culled} shadow rays culled vs {all}"
        );
    }
}

/// The emitter VPLs are a sequence of their own (`--direct-vpls`): their number changes the
/// shadow rays and the noise, never the mean. One emitter VPL per pass (so 7 of the 8 camera
/// samples see none: only the pixel's whole pass is unbiased) against 64 (8 per sample), on the
/// Cornell box and on the light next to a wall, where most of the direct light near the light is
/// bounded away and comes back through residual rays. Without shadow-ray culling, so that the
/// shadow rays count the emitter VPLs (culling decides against each receiver's VPL sum, which the
/// emitter VPLs change: with the 192 light paths of the defaults then, 64 weak emitter VPLs traced
/// fewer rays than one).
#[test]
fn the_number_of_emitter_vpls_changes_the_noise_not_the_mean() {
    for name in ["cornell-box", "stiff/light-near-wall"] {
        let (few, many) = same_mean_with(
            &format!("{name}: 1 vs 64 emitter VPLs"),
            &scene_named(name),
            |s, many| {
                s.ir.shadow_cull = Some(0.0);
                s.ir.direct_vpls = Some(if many { 64 } else { 1 });
            },
        );
        assert!(few < many, "{name}: {few} vs {many} shadow rays");
    }
}
