//! Scenes with closed-form answers.

use crate::util::{assert_within, measure};
use glam::{DVec3, Vec3};
use radiant::camera::CameraDesc;
use radiant::integrator::IntegratorKind;
use radiant::material::MaterialParams;
use radiant::render::RenderSettings;
use radiant::scene::{Scene, SceneDescription, TriangleMesh};
use std::f64::consts::PI;

/// A UV sphere of `radius` at the origin whose triangles face inward.
fn inward_sphere(radius: f32, rings: u32, segments: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut positions = Vec::new();
    for i in 0..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segments {
            let phi = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
            positions.push(
                radius
                    * Vec3::new(
                        theta.sin() * phi.cos(),
                        theta.cos(),
                        theta.sin() * phi.sin(),
                    ),
            );
        }
    }
    let mut triangles = Vec::new();
    let idx = |i: u32, j: u32| i * segments + j % segments;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1));
            // Poles make some of these degenerate; skip those here, as the loader would.
            for t in [[a, c, b], [b, c, d]] {
                let [p, q, r] = t.map(|k| positions[k as usize]);
                let n = (q - p).cross(r - p);
                if n.length() > 1e-7 {
                    // Inward: the normal points toward the centre.
                    let t = if n.dot(p + q + r) < 0.0 {
                        t
                    } else {
                        [t[0], t[2], t[1]]
                    };
                    triangles.push(t);
                }
            }
        }
    }
    (positions, triangles)
}

fn description(
    name: &str,
    camera: CameraDesc,
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    material: Vec<u32>,
    materials: Vec<MaterialParams>,
) -> SceneDescription {
    SceneDescription {
        name: name.into(),
        source: format!("<test>/{name}").into(),
        camera,
        resolution: (32, 32),
        render: Default::default(),
        mesh: TriangleMesh {
            positions,
            normals: None,
            uvs: None,
            triangles,
            material,
        },
        materials,
        point_lights: vec![],
        spot_lights: vec![],
        textures: vec![],
        stats: Default::default(),
    }
}

/// Inside a closed surface of albedo ρ emitting L_e everywhere, radiance is L_e / (1 − ρ)
/// in every direction (L = L_e + ρ L). Paths are long at ρ = 0.8, so roulette and MIS over
/// hundreds of emitters are both exercised.
#[test]
fn white_furnace_sphere_has_radiance_le_over_one_minus_rho_path() {
    white_furnace_sphere_has_radiance_le_over_one_minus_rho(IntegratorKind::Path);
}

#[test]
fn white_furnace_sphere_has_radiance_le_over_one_minus_rho_ir() {
    white_furnace_sphere_has_radiance_le_over_one_minus_rho(IntegratorKind::Ir);
}

fn white_furnace_sphere_has_radiance_le_over_one_minus_rho(kind: IntegratorKind) {
    for rho in [0.5f32, 0.8] {
        let (positions, triangles) = inward_sphere(1.0, 24, 48);
        let n = triangles.len();
        let le = Vec3::new(0.5, 1.0, 2.0);
        let mat = MaterialParams {
            name: "furnace".into(),
            kd: Vec3::splat(rho),
            ke: le,
            ..Default::default()
        };
        let camera = CameraDesc {
            eye: Vec3::new(0.1, 0.2, -0.3),
            target: Vec3::new(0.3, 0.1, 1.0),
            up: Vec3::Y,
            fov_y_degrees: 90.0,
        };
        let scene = Scene::new(description(
            "furnace",
            camera,
            positions,
            triangles,
            vec![0; n],
            vec![mat],
        ))
        .unwrap();
        let m = measure(
            &scene,
            &RenderSettings {
                spp: Some(64),
                seed: 11,
                integrator: kind,
                ..Default::default()
            },
        );
        assert_eq!(m.invalid, 0);
        let expected = le.as_dvec3() / (1.0 - rho as f64);
        eprintln!(
            "furnace rho {rho}: {:?} ± {:?}, expected {:?}",
            m.mean, m.std_error, expected
        );
        assert_within(
            &format!("{kind:?}: furnace rho = {rho}"),
            m.mean,
            expected,
            m.std_error,
            4.0,
        );
    }
}

/// Irradiance at a point a height h below the centre of a parallel square emitter of side 2a:
/// E = 4 L_e · π · F with the corner form factor
/// F = 1/(2π) [ a/√(a²+h²) atan(a/√(a²+h²)) · 2 ] (a square, so both terms agree).
fn irradiance_below_square_centre(le: f64, a: f64, h: f64) -> f64 {
    let s = (a * a + h * h).sqrt();
    let corner = (1.0 / (2.0 * PI)) * 2.0 * (a / s) * (a / s).atan();
    4.0 * le * PI * corner
}

/// A diffuse floor (albedo ρ) under a large black-bodied square emitter, nothing else: the floor's
/// radiance is ρ/π·E, with E in closed form. The camera looks straight down at the point below the
/// emitter's centre with a narrow field of view, so E is constant over the image to 1e-5.
#[test]
fn floor_under_square_emitter_matches_closed_form_irradiance_path() {
    floor_under_square_emitter_matches_closed_form_irradiance(IntegratorKind::Path);
}

#[test]
fn floor_under_square_emitter_matches_closed_form_irradiance_ir() {
    floor_under_square_emitter_matches_closed_form_irradiance(IntegratorKind::Ir);
}

fn floor_under_square_emitter_matches_closed_form_irradiance(kind: IntegratorKind) {
    let (a, h, le, rho) = (1.0f32, 0.5f32, 3.0f32, 0.6f32);
    let positions = vec![
        // floor, 20 × 20, facing up
        Vec3::new(-10.0, 0.0, -10.0),
        Vec3::new(10.0, 0.0, -10.0),
        Vec3::new(10.0, 0.0, 10.0),
        Vec3::new(-10.0, 0.0, 10.0),
        // emitter at height h, facing down
        Vec3::new(-a, h, -a),
        Vec3::new(a, h, -a),
        Vec3::new(a, h, a),
        Vec3::new(-a, h, a),
    ];
    let triangles = vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]];
    let floor = MaterialParams {
        name: "floor".into(),
        kd: Vec3::splat(rho),
        ..Default::default()
    };
    let light = MaterialParams {
        name: "light".into(),
        kd: Vec3::ZERO,
        ke: Vec3::splat(le),
        ..Default::default()
    };
    let camera = CameraDesc {
        eye: Vec3::new(0.0, 0.25, 0.0),
        target: Vec3::ZERO,
        up: Vec3::Z,
        fov_y_degrees: 0.5,
    };
    let desc = description(
        "irradiance",
        camera,
        positions,
        triangles,
        vec![0, 0, 1, 1],
        vec![floor, light],
    );
    let scene = Scene::new(desc).unwrap();
    let m = measure(
        &scene,
        &RenderSettings {
            spp: Some(64),
            seed: 5,
            integrator: kind,
            ..Default::default()
        },
    );
    assert_eq!(m.invalid, 0);
    let expected = rho as f64 / PI * irradiance_below_square_centre(le as f64, a as f64, h as f64);
    eprintln!(
        "floor radiance {:?} ± {:?}, expected {expected}",
        m.mean, m.std_error
    );
    assert_within(
        &format!("{kind:?}: floor radiance"),
        m.mean,
        DVec3::splat(expected),
        m.std_error,
        4.0,
    );
}

/// Lossless mirrors and glass leave a uniform radiance field uniform: inside the furnace, a
/// glass ball (η = 1.5) and a perfect mirror ball in view change nothing, so every pixel still
/// sees L_e/(1 − ρ). This exercises specular chains (refraction in and out, total internal
/// reflection, mirror bounces) and the radiance scaling by η² inside the glass.
#[test]
fn furnace_with_glass_and_mirror_balls_stays_uniform_path() {
    furnace_with_glass_and_mirror_balls_stays_uniform(IntegratorKind::Path);
}

#[test]
fn furnace_with_glass_and_mirror_balls_stays_uniform_ir() {
    furnace_with_glass_and_mirror_balls_stays_uniform(IntegratorKind::Ir);
}

fn furnace_with_glass_and_mirror_balls_stays_uniform(kind: IntegratorKind) {
    let rho = 0.5f32;
    let (mut positions, mut triangles) = inward_sphere(1.0, 24, 48);
    let wall = triangles.len();
    let mut material = vec![0u32; wall];
    for (center, id) in [
        (Vec3::new(-0.25, 0.0, 0.45), 1u32),
        (Vec3::new(0.28, 0.05, 0.5), 2),
    ] {
        let (p, t) = inward_sphere(0.22, 16, 32);
        let base = positions.len() as u32;
        positions.extend(p.into_iter().map(|q| q + center));
        // Reverse the winding: these balls face outward.
        triangles.extend(t.iter().map(|t| [base + t[0], base + t[2], base + t[1]]));
        material.extend(std::iter::repeat_n(id, t.len()));
    }
    let le = Vec3::new(1.0, 0.5, 0.25);
    let materials = vec![
        MaterialParams {
            name: "furnace".into(),
            kd: Vec3::splat(rho),
            ke: le,
            ..Default::default()
        },
        MaterialParams {
            name: "glass".into(),
            kd: Vec3::ZERO,
            illum: 7,
            ni: 1.5,
            ..Default::default()
        },
        MaterialParams {
            name: "mirror".into(),
            kd: Vec3::ZERO,
            ks: Vec3::ONE,
            illum: 3,
            ..Default::default()
        },
    ];
    let camera = CameraDesc {
        eye: Vec3::new(0.0, 0.0, -0.4),
        target: Vec3::new(0.0, 0.0, 0.5),
        up: Vec3::Y,
        fov_y_degrees: 60.0,
    };
    let scene = Scene::new(description(
        "specular-furnace",
        camera,
        positions,
        triangles,
        material,
        materials,
    ))
    .unwrap();
    assert!(scene.features().specular);
    let m = measure(
        &scene,
        &RenderSettings {
            spp: Some(64),
            seed: 2,
            integrator: kind,
            ..Default::default()
        },
    );
    assert_eq!(m.invalid, 0);
    let expected = le.as_dvec3() / (1.0 - rho as f64);
    eprintln!(
        "specular furnace: {:?} ± {:?}, expected {:?}",
        m.mean, m.std_error, expected
    );
    assert_within(
        &format!("{kind:?}: furnace with glass and mirror"),
        m.mean,
        expected,
        m.std_error,
        4.0,
    );
    // The balls fill a good part of the view, so the test is about them, not the wall.
    let cam = radiant::camera::Camera::new(scene.camera(), 32, 32).unwrap();
    let mut seen = [0usize; 3];
    for y in 0..32 {
        for x in 0..32 {
            let ray = cam.generate_ray(glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            seen[scene.intersect(&ray).unwrap().material as usize] += 1;
        }
    }
    assert!(
        seen[1] > 100 && seen[2] > 100,
        "pixels per material (wall, glass, mirror): {seen:?}"
    );
}
