//! The Cornell box against an independent renderer, and the same box at other scales.

use crate::util::{assert_within, cornell, measure};
use glam::{DVec3, Vec3};
use radiant::integrator::IntegratorKind;
use radiant::render::RenderSettings;
use radiant::scene::Scene;

use crate::util::INDEPENDENT_MEAN;

#[test]
fn cornell_box_mean_agrees_with_independent_renderer() {
    let scene = Scene::embedded("cornell-box").unwrap();
    let settings = RenderSettings {
        spp: Some(256),
        seed: 7,
        resolution: Some((256, 256)),
        integrator: IntegratorKind::Path,
        ..Default::default()
    };
    let m = measure(&scene, &settings);
    assert_eq!(m.invalid, 0);
    // Our standard error, plus the reference's rounding to 4 decimals (uniform: half-width/√3).
    let sigma = (m.std_error * m.std_error + DVec3::splat((0.5e-4f64 / 3f64.sqrt()).powi(2)))
        .map(f64::sqrt);
    eprintln!(
        "Cornell box mean {:?} ± {:?} (independent: {:?})",
        m.mean, sigma, INDEPENDENT_MEAN
    );
    // 4σ: a two-sided false alarm rate below 1e-4 per channel.
    assert_within(
        "Cornell box image mean",
        m.mean,
        DVec3::from_array(INDEPENDENT_MEAN),
        sigma,
        4.0,
    );
    // The standard error the tolerance rests on is itself small: under 0.1 % of the mean.
    assert!(
        (m.std_error / m.mean).max_element() < 1e-3,
        "too noisy to be a test: {:?}",
        m.std_error
    );
}

#[test]
fn scaled_and_translated_boxes_give_the_same_image() {
    let settings = RenderSettings {
        spp: Some(32),
        seed: 3,
        resolution: Some((64, 64)),
        ..Default::default()
    };
    let base = measure(&Scene::new(cornell(1.0, Vec3::ZERO)).unwrap(), &settings);
    // Same scene, another seed: the size of pure noise between two renders.
    let other_seed = measure(
        &Scene::new(cornell(1.0, Vec3::ZERO)).unwrap(),
        &RenderSettings {
            seed: 4,
            ..settings.clone()
        },
    );
    let noise = base.image.rmse(&other_seed.image).unwrap();
    for (scale, translate) in [
        (1e-3f32, Vec3::ZERO),
        (1e5, Vec3::ZERO),
        (1.0, Vec3::new(-3e3, 2e3, 1e3)),
    ] {
        let m = measure(&Scene::new(cornell(scale, translate)).unwrap(), &settings);
        assert_eq!(m.invalid, 0, "scale {scale}");
        let sigma = (base.std_error * base.std_error + m.std_error * m.std_error).map(f64::sqrt);
        assert_within(
            &format!("mean at scale {scale}, offset {translate}"),
            m.mean,
            base.mean,
            sigma,
            4.0,
        );
        // With the same seed the paths are the same up to rounding: the images differ far less
        // than two independent renders do (light leaks or self-intersection would not).
        let d = m.image.rmse(&base.image).unwrap();
        assert!(
            d < 0.5 * noise,
            "scale {scale}: rmse to unscaled {d:.4} vs seed-to-seed noise {noise:.4}"
        );
    }
}
