//! Light tests: power against Monte Carlo integrals and closed forms, sampling densities against
//! their evaluation, irradiance against Lambert's polygon formula, one-sidedness, and the power
//! distribution of the light set. Tolerances: 5 standard errors of the estimator (a false alarm
//! has probability ≈ 6e-7 per check), fixed seeds.

use super::*;
use crate::material::test_support::{
    chi_square, mean_and_standard_error, sidak_significance, SplitMix64,
};
use crate::sampling::warp::square_to_uniform_sphere;
use std::f32::consts::PI;

/// Asserts `|estimate − expected| ≤ 5 SE` (SE from the samples themselves).
fn assert_within_standard_error(what: &str, samples: Vec<f64>, expected: f64) {
    let (mean, se) = mean_and_standard_error(samples.into_iter());
    assert!(
        (mean - expected).abs() <= 5.0 * se + 1e-9 * expected.abs(),
        "{what}: Monte Carlo {mean} ± {se} vs expected {expected}"
    );
}

fn triangle() -> AreaLight {
    AreaLight::new(
        [
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(1.5, 2.0, 0.2),
            Vec3::new(0.3, 2.4, 1.1),
        ],
        Vec3::new(3.0, 2.0, 1.0),
    )
    .unwrap()
}

/// Square of side `2a` at height `h` above the origin, facing down (−y), as two triangles.
fn square_light_set(a: f32, h: f32, le: Vec3) -> LightSet {
    let positions = [
        Vec3::new(-a, h, -a),
        Vec3::new(a, h, -a),
        Vec3::new(a, h, a),
        Vec3::new(-a, h, a),
    ];
    // Winding chosen so (p1 − p0) × (p2 − p0) points down.
    let triangles = [[0, 1, 2], [0, 2, 3]];
    LightSet::new(&positions, &triangles, |_| le, &[], &[]).unwrap()
}

/// Irradiance at `x` with normal `n` from a polygon of uniform radiance `le` wholly above x's
/// tangent plane, by Lambert's formula `E = (Le/2) |Σ_i Θ_i n·unit(R_i × R_{i+1})|`, with
/// `R_i = v_i − x` and Θ_i the angle between consecutive R.
fn lambert_polygon_irradiance(x: Vec3, n: Vec3, polygon: &[Vec3], le: f32) -> f64 {
    let mut sum = 0.0f64;
    for i in 0..polygon.len() {
        let r0 = (polygon[i] - x).as_dvec3().normalize();
        let r1 = (polygon[(i + 1) % polygon.len()] - x)
            .as_dvec3()
            .normalize();
        let angle = r0.dot(r1).clamp(-1.0, 1.0).acos();
        sum += angle * n.as_dvec3().dot(r0.cross(r1).normalize());
    }
    0.5 * le as f64 * sum.abs()
}

/// Point-to-square form factor, point below the centre of a square of side 2a at height h:
/// four corner rectangles a × a, each `(1/2π)[A/√(1+A²) atan(B/√(1+A²)) + (A↔B)]`, A = B = a/h.
fn square_form_factor(a: f64, h: f64) -> f64 {
    let x = a / h;
    let s = (1.0 + x * x).sqrt();
    4.0 * (2.0 * x / s * (x / s).atan()) / (2.0 * std::f64::consts::PI)
}

#[test]
fn area_light_power_is_the_integral_of_its_emitted_radiance() {
    // Φ = ∫_A ∫_{S²} Le(p, w) |n·w| dω dA, estimated with uniform points and uniform directions on
    // the whole sphere (so the back side must contribute zero), against π Le A.
    let light = Light::Area(triangle());
    let Light::Area(tri) = light else {
        unreachable!()
    };
    let [p0, p1, p2] = tri.vertices;
    let area = 0.5 * (p1 - p0).cross(p2 - p0).length();
    let mut rng = SplitMix64::new(11);
    let samples: Vec<f64> = (0..200_000)
        .map(|_| {
            let w = square_to_uniform_sphere(rng.next_vec2());
            let le = light.radiance(tri.vertices[0], w).x;
            (le * tri.normal.dot(w).abs() * 4.0 * PI * area) as f64
        })
        .collect();
    assert_within_standard_error("area light power", samples, light.power().x as f64);
    assert!((light.power().x - PI * 3.0 * area).abs() < 1e-5 * light.power().x);
}

#[test]
fn spot_light_power_matches_its_integral_and_the_closed_form() {
    let desc = |cone: f32, start: f32| SpotLightDesc {
        position: Vec3::new(1.0, 2.0, 3.0),
        target: Vec3::new(1.5, 0.0, 3.2),
        intensity: Vec3::new(10.0, 5.0, 2.0),
        cone_angle_degrees: cone,
        falloff_start_degrees: start,
    };
    let mut rng = SplitMix64::new(12);
    for (cone, start) in [(30.0, 20.0), (60.0, 0.0), (45.0, 45.0), (120.0, 90.0)] {
        let spot = SpotLight::new(&desc(cone, start)).unwrap();
        let light = Light::Spot(spot);
        // Independent estimate: ∫ I(w) dω with uniform directions on the sphere.
        let integral: Vec<f64> = (0..200_000)
            .map(|_| {
                let w = square_to_uniform_sphere(rng.next_vec2());
                (spot.intensity_toward(w).x * 4.0 * PI) as f64
            })
            .collect();
        let power = light.power().x as f64;
        assert_within_standard_error("spot ∫ I dω", integral, power);
        // The emission sampler's mean weight is the flux.
        let weights: Vec<f64> = (0..200_000)
            .map(|_| {
                let e = light
                    .sample_emission(rng.next_vec2(), rng.next_vec2())
                    .unwrap();
                assert!(spot.frame.n.dot(e.dir) >= spot.cos_cone - 1e-5);
                e.weight.x as f64
            })
            .collect();
        assert_within_standard_error("spot emission weight", weights, power);
        // A hard cone (start = cone) is 2π I (1 − cos θ).
        if cone == start {
            let hard = 2.0 * std::f64::consts::PI * 10.0 * (1.0 - (cone as f64).to_radians().cos());
            assert!((power - hard).abs() < 1e-4 * hard);
        }
    }
}

#[test]
fn point_light_power_and_inverse_square_law() {
    let light = Light::Point(
        PointLight::new(&PointLightDesc {
            position: Vec3::new(0.0, 3.0, 0.0),
            intensity: Vec3::new(2.0, 1.0, 0.5),
        })
        .unwrap(),
    );
    assert!((light.power() - 4.0 * PI * Vec3::new(2.0, 1.0, 0.5)).length() < 1e-5);
    let s = light
        .sample_li(Vec3::new(0.0, 1.0, 0.0), Vec2::ZERO)
        .unwrap();
    assert!(s.delta && s.pdf == 1.0 && s.n == Vec3::ZERO && (s.dist - 2.0).abs() < 1e-6);
    assert!((s.value - Vec3::new(0.5, 0.25, 0.125)).length() < 1e-6);
    assert!((s.wi - Vec3::Y).length() < 1e-6);
    assert!(light.is_delta() && light.pdf_li(Vec3::ZERO, Vec3::Y) == 0.0);
    assert!(light
        .sample_li(Vec3::new(0.0, 3.0, 0.0), Vec2::ZERO)
        .is_none());
    let mut rng = SplitMix64::new(13);
    let (mean_dir, weight): (Vec3, Vec3) = (0..100_000)
        .map(|_| {
            let e = light
                .sample_emission(rng.next_vec2(), rng.next_vec2())
                .unwrap();
            (e.dir, e.weight)
        })
        .fold((Vec3::ZERO, Vec3::ZERO), |(a, b), (d, w)| (a + d, b + w));
    // Isotropic: mean direction ≈ 0 (each coordinate has SD 1/√3, SE 1/√(3·1e5) ≈ 0.0018).
    assert!((mean_dir / 1e5).abs().max_element() < 5.0 * 0.0018);
    assert!((weight / 1e5 - light.power()).length() < 1e-3 * light.power().length());
}

#[test]
fn sampled_light_points_report_the_density_pdf_li_evaluates() {
    let light = Light::Area(triangle());
    let mut rng = SplitMix64::new(14);
    for _ in 0..10_000 {
        let reference = Vec3::new(
            rng.next_f32() * 4.0 - 2.0,
            rng.next_f32() * 1.9,
            rng.next_f32() * 4.0 - 2.0,
        );
        let Some(s) = light.sample_li(reference, rng.next_vec2()) else {
            continue;
        };
        assert!(!s.delta && s.pdf > 0.0 && s.pdf.is_finite());
        assert!((reference + s.wi * s.dist - s.p).length() < 1e-4);
        let pdf = light.pdf_li(reference, s.p);
        assert!((pdf - s.pdf).abs() <= 1e-4 * s.pdf, "{pdf} vs {}", s.pdf);
        assert_eq!(s.value, light.radiance(s.p, -s.wi));
    }
}

#[test]
fn irradiance_below_a_square_light_matches_the_form_factor() {
    // E = Le π F at a point below the centre, estimated as Σ value cos θ / (pdf · pmf) with the light
    // chosen by the set: checks sample_li densities, light choice and the triangles together.
    let (a, h, le) = (0.5f32, 1.3f32, 4.0f32);
    let set = square_light_set(a, h, Vec3::splat(le));
    let (x, n) = (Vec3::ZERO, Vec3::Y);
    let closed_form = le as f64 * std::f64::consts::PI * square_form_factor(a as f64, h as f64);
    let square = [
        Vec3::new(-a, h, -a),
        Vec3::new(a, h, -a),
        Vec3::new(a, h, a),
        Vec3::new(-a, h, a),
    ];
    let lambert = lambert_polygon_irradiance(x, n, &square, le);
    assert!(
        (lambert - closed_form).abs() < 1e-6 * closed_form,
        "{lambert} vs {closed_form}"
    );
    let mut rng = SplitMix64::new(15);
    let samples: Vec<f64> = (0..200_000)
        .map(|_| {
            let (j, pmf, _) = set.sample(rng.next_f32()).unwrap();
            let s = set.lights()[j].sample_li(x, rng.next_vec2()).unwrap();
            (s.value.x * n.dot(s.wi).max(0.0) / (s.pdf * pmf)) as f64
        })
        .collect();
    assert_within_standard_error("irradiance under a square", samples, closed_form);
}

#[test]
fn irradiance_from_a_triangle_matches_lamberts_polygon_formula() {
    let tri = triangle();
    let light = Light::Area(tri);
    let (x, n) = (
        Vec3::new(0.4, 0.0, 0.3),
        Vec3::new(0.1, 1.0, -0.2).normalize(),
    );
    let expected = lambert_polygon_irradiance(x, n, &tri.vertices, tri.le.x);
    let mut rng = SplitMix64::new(16);
    let samples: Vec<f64> = (0..200_000)
        .map(|_| {
            light
                .sample_li(x, rng.next_vec2())
                .map_or(0.0, |s| (s.value.x * n.dot(s.wi).max(0.0) / s.pdf) as f64)
        })
        .collect();
    assert_within_standard_error("irradiance from a triangle", samples, expected);
}

#[test]
fn area_lights_emit_on_the_front_side_only() {
    // The square faces down; a point above it sees its back.
    let set = square_light_set(0.5, 1.0, Vec3::ONE);
    let above = Vec3::new(0.1, 2.0, 0.0);
    let mut rng = SplitMix64::new(17);
    for light in set.lights() {
        let Light::Area(tri) = light else {
            unreachable!()
        };
        assert!(tri.normal.dot(Vec3::NEG_Y) > 0.999);
        for _ in 0..1000 {
            assert!(light.sample_li(above, rng.next_vec2()).is_none());
        }
        let centre = (tri.vertices[0] + tri.vertices[1] + tri.vertices[2]) / 3.0;
        assert_eq!(light.pdf_li(above, centre), 0.0);
        assert_eq!(light.radiance(centre, Vec3::Y), Vec3::ZERO);
        assert_eq!(light.radiance(centre, Vec3::NEG_Y), Vec3::ONE);
        // On the light's own plane or at its own point: no sample, no NaN.
        let on_plane = Vec3::new(3.0, 1.0, 0.0);
        assert!(light.sample_li(on_plane, rng.next_vec2()).is_none());
        assert_eq!(light.pdf_li(centre, centre), 0.0);
        assert_eq!(light.pdf_li(on_plane, centre), 0.0);
    }
}

#[test]
fn area_emission_is_cosine_weighted_and_carries_the_power() {
    let tri = triangle();
    let light = Light::Area(tri);
    let mut rng = SplitMix64::new(18);
    let mut cosines = Vec::new();
    for _ in 0..100_000 {
        let e = light
            .sample_emission(rng.next_vec2(), rng.next_vec2())
            .unwrap();
        let cos = tri.normal.dot(e.dir);
        assert!(cos > 0.0 && (e.dir.length() - 1.0).abs() < 1e-5);
        assert!((e.pdf_pos - 1.0 / tri.area).abs() < 1e-6 / tri.area);
        assert!((e.pdf_dir - cos / PI).abs() < 1e-4);
        // Le cos / (pdf_pos pdf_dir) = π Le A: every weight is the power.
        assert!((e.weight - light.power()).length() < 1e-4 * light.power().length());
        assert_eq!((e.le, e.n), (tri.le, tri.normal));
        // The point lies on the triangle: its barycentric coordinates are all in [0, 1].
        let [p0, p1, p2] = tri.vertices;
        let d = (p1 - p0).cross(p2 - p0);
        let b1 = (e.p - p0).cross(p2 - p0).dot(d) / d.length_squared();
        let b2 = (p1 - p0).cross(e.p - p0).dot(d) / d.length_squared();
        assert!(b1 >= -1e-5 && b2 >= -1e-5 && b1 + b2 <= 1.0 + 1e-5);
        cosines.push(cos as f64);
    }
    // Cosine-weighted directions have E[cos θ] = 2/3.
    assert_within_standard_error("mean emission cosine", cosines, 2.0 / 3.0);
}

#[test]
fn light_choice_frequencies_follow_the_power_pmf() {
    let positions = [
        Vec3::ZERO,
        Vec3::X,
        Vec3::Z,
        Vec3::new(5.0, 0.0, 0.0),
        Vec3::new(5.0, 0.0, 2.0),
        Vec3::new(7.0, 0.0, 0.0),
    ];
    let triangles = [[0, 1, 2], [3, 4, 5], [0, 2, 1]];
    let emission = [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::ZERO,
        Vec3::new(6.0, 0.0, 0.0),
    ];
    let points = [PointLightDesc {
        position: Vec3::Y,
        intensity: Vec3::new(0.1, 0.2, 0.3),
    }];
    let spots = [SpotLightDesc {
        position: Vec3::Y,
        target: Vec3::ZERO,
        intensity: Vec3::splat(2.0),
        cone_angle_degrees: 40.0,
        falloff_start_degrees: 30.0,
    }];
    let set = LightSet::new(&positions, &triangles, |t| emission[t], &points, &spots).unwrap();
    assert_eq!(set.lights().len(), 4);
    assert_eq!(set.light_of_triangle(0), Some(0));
    assert_eq!(set.light_of_triangle(1), None);
    assert_eq!(set.light_of_triangle(2), Some(1));
    assert_eq!(set.light_of_triangle(99), None);
    let total: Vec3 = set.lights().iter().map(Light::power).sum();
    assert!((set.total_power() - total).length() < 1e-6 * total.length());
    // pmf ∝ channel-mean power.
    let means: Vec<f32> = set
        .lights()
        .iter()
        .map(|l| l.power().element_sum() / 3.0)
        .collect();
    let sum: f32 = means.iter().sum();
    for (j, m) in means.iter().enumerate() {
        assert!((set.pmf(j) - m / sum).abs() < 1e-6);
    }
    // Frequencies: chi-square at significance 1e-3 (one test).
    let n = 100_000;
    let mut rng = SplitMix64::new(19);
    let mut observed = vec![0.0; set.lights().len()];
    for _ in 0..n {
        let (j, pmf, remapped) = set.sample(rng.next_f32()).unwrap();
        assert!((pmf - set.pmf(j)).abs() < 1e-7 && (0.0..1.0).contains(&remapped));
        observed[j] += 1.0;
    }
    let expected: Vec<f64> = (0..set.lights().len())
        .map(|j| set.pmf(j) as f64 * n as f64)
        .collect();
    let result = chi_square(&observed, &expected);
    assert!(result.p_value > sidak_significance(1e-3, 1), "{result:?}");
}

#[test]
fn bad_light_input_is_a_clear_error() {
    let positions = [Vec3::ZERO, Vec3::X, Vec3::Z];
    let none = |_| Vec3::ZERO;
    let e = LightSet::new(&positions, &[[0, 1, 2]], none, &[], &[]).unwrap_err();
    assert!(e.contains("no emitter"), "{e}");
    let e = LightSet::new(&positions, &[[0, 1, 7]], |_| Vec3::ONE, &[], &[]).unwrap_err();
    assert!(e.contains("out of range"), "{e}");
    let e = LightSet::new(&positions, &[[0, 1, 2]], |_| Vec3::splat(-1.0), &[], &[]).unwrap_err();
    assert!(e.contains("non-negative"), "{e}");
    // A degenerate emitter is skipped, leaving nothing that emits.
    let e = LightSet::new(&positions, &[[0, 1, 1]], |_| Vec3::ONE, &[], &[]).unwrap_err();
    assert!(e.contains("no emitter"), "{e}");
    let dark = [PointLightDesc {
        position: Vec3::Y,
        intensity: Vec3::ZERO,
    }];
    let e = LightSet::new(&positions, &[], none, &dark, &[]).unwrap_err();
    assert!(e.contains("zero power"), "{e}");
    let nan = [PointLightDesc {
        position: Vec3::NAN,
        intensity: Vec3::ONE,
    }];
    assert!(LightSet::new(&positions, &[], none, &nan, &[])
        .unwrap_err()
        .contains("point light 0"));
    let spot = SpotLightDesc {
        position: Vec3::Y,
        target: Vec3::ZERO,
        intensity: Vec3::ONE,
        cone_angle_degrees: 30.0,
        falloff_start_degrees: 20.0,
    };
    for (bad, needle) in [
        (
            SpotLightDesc {
                target: Vec3::Y,
                ..spot
            },
            "differ",
        ),
        (
            SpotLightDesc {
                cone_angle_degrees: 0.0,
                ..spot
            },
            "cone angle",
        ),
        (
            SpotLightDesc {
                cone_angle_degrees: 200.0,
                ..spot
            },
            "cone angle",
        ),
        (
            SpotLightDesc {
                falloff_start_degrees: 31.0,
                ..spot
            },
            "falloff",
        ),
        (
            SpotLightDesc {
                falloff_start_degrees: f32::NAN,
                ..spot
            },
            "falloff",
        ),
        (
            SpotLightDesc {
                intensity: Vec3::splat(-1.0),
                ..spot
            },
            "intensity",
        ),
    ] {
        let e = LightSet::new(&positions, &[], none, &[], &[bad]).unwrap_err();
        assert!(e.contains(needle) && e.contains("spot light 0"), "{e}");
    }
}
