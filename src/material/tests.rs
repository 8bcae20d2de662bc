//! Property tests shared by the non-delta BSDFs: sampling agrees with `pdf` (chi-square), sample
//! weights agree with `eval`, energy is conserved, reflection is reciprocal; plus the MTL mapping.

use super::test_support::{
    chi_square, mean_and_standard_error, sidak_significance, SpherePartition, SplitMix64,
};
use super::*;

/// Direction at polar angle `theta_degrees` from +z, azimuth `phi` radians.
fn direction(theta_degrees: f32, phi: f32) -> Vec3 {
    let t = theta_degrees.to_radians();
    Vec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos())
}

fn glossy(kd: f32, ks: f32, ns: f32) -> Bsdf {
    Bsdf::Glossy(Glossy::new(Vec3::splat(kd), Vec3::splat(ks), ns))
}

/// A BSDF, an outgoing direction and the partition that resolves its lobes.
struct Case {
    name: String,
    bsdf: Bsdf,
    wo: Vec3,
}

impl Case {
    fn new(name: &str, bsdf: Bsdf, theta_o: f32) -> Case {
        Case {
            name: format!("{name} at θo = {theta_o}°"),
            bsdf,
            wo: direction(theta_o, 0.7),
        }
    }

    /// Cells around the Phong axis R(wo) for glossy BSDFs, around the side's normal for diffuse.
    fn partition(&self) -> SpherePartition {
        match self.bsdf {
            Bsdf::Glossy(g) => {
                SpherePartition::new(reflect_local(self.wo), g.exponent.max(1.0), 8, 24, 24)
            }
            _ => SpherePartition::new(Vec3::Z * self.wo.z.signum(), 1.0, 8, 24, 24),
        }
    }
}

/// Every non-delta configuration the tests cover: each BSDF the brief names, at several
/// incidences, from both sides.
fn cases() -> Vec<Case> {
    let mut cases = vec![
        Case::new(
            "diffuse",
            Bsdf::Diffuse(Diffuse::new(Vec3::new(0.5, 0.3, 0.8))),
            30.0,
        ),
        Case::new(
            "diffuse (back side)",
            Bsdf::Diffuse(Diffuse::new(Vec3::splat(0.7))),
            125.0,
        ),
    ];
    for ns in [1.0, 10.0, 100.0, 1.0e4] {
        for theta in [1.0, 45.0, 80.0] {
            cases.push(Case::new(
                &format!("glossy Ns={ns}"),
                glossy(0.3, 0.6, ns),
                theta,
            ));
        }
    }
    cases.push(Case::new(
        "glossy Ns=10 (back side)",
        glossy(0.3, 0.6, 10.0),
        140.0,
    ));
    cases.push(Case::new(
        "glossy Ns=1e4 (back side)",
        glossy(0.3, 0.6, 1.0e4),
        110.0,
    ));
    cases.push(Case::new(
        "glossy kd+ks=1 Ns=30",
        glossy(0.4, 0.6, 30.0),
        20.0,
    ));
    cases.push(Case::new(
        "glossy coloured Ns=50",
        Bsdf::Glossy(Glossy::new(
            Vec3::new(0.6, 0.1, 0.05),
            Vec3::new(0.1, 0.3, 0.3),
            50.0,
        )),
        60.0,
    ));
    cases.push(Case::new(
        "glossy Ks only Ns=0",
        glossy(0.0, 0.8, 0.0),
        50.0,
    ));
    cases
}

#[test]
fn sampling_matches_pdf_by_chi_square() {
    // Mitsuba/pbrt-v4 style: histogram N samples over a partition of the sphere, compare with N·∫pdf
    // per cell (plus one cell for `None`, whose probability is 1 − ∫pdf), overall significance
    // 1e-3 with Šidák correction over all cases. Seeds are fixed, so this is deterministic.
    const N: usize = 400_000;
    let cases = cases();
    let alpha = sidak_significance(1e-3, cases.len());
    let mut rng = SplitMix64::new(0x5eed_0001);
    for case in &cases {
        let partition = case.partition();
        let mut observed = vec![0.0; partition.len() + 1];
        for _ in 0..N {
            let s = case.bsdf.sample(
                case.wo,
                rng.next_f32(),
                rng.next_vec2(),
                TransportMode::Radiance,
            );
            match s {
                Some(s) => observed[partition.cell(s.wi)] += 1.0,
                None => observed[partition.len()] += 1.0,
            }
        }
        let mut expected: Vec<f64> = partition
            .integrate(|wi| case.bsdf.pdf(case.wo, wi) as f64, 16)
            .into_iter()
            .map(|p| p * N as f64)
            .collect();
        let total: f64 = expected.iter().sum::<f64>() / N as f64;
        assert!(total <= 1.0 + 2e-3, "{}: ∫pdf = {total}", case.name);
        expected.push((N as f64 * (1.0 - total)).max(0.0));
        let result = chi_square(&observed, &expected);
        assert!(
            result.p_value > alpha,
            "{}: chi-square rejects sampling against pdf: χ² = {:.1}, {} dof, p = {:.2e} < α = {alpha:.2e}",
            case.name,
            result.statistic,
            result.dof,
            result.p_value
        );
    }
}

#[test]
fn sample_weight_equals_eval_cos_over_pdf() {
    let mut rng = SplitMix64::new(0x5eed_0002);
    for case in cases() {
        for _ in 0..20_000 {
            let Some(s) = case.bsdf.sample(
                case.wo,
                rng.next_f32(),
                rng.next_vec2(),
                TransportMode::Radiance,
            ) else {
                continue;
            };
            assert!(
                !s.delta && (s.wi.length() - 1.0).abs() < 1e-4,
                "{}",
                case.name
            );
            assert!(
                s.wi.z * case.wo.z > 0.0,
                "{}: reflection stays on wo's side",
                case.name
            );
            let pdf = case.bsdf.pdf(case.wo, s.wi);
            assert!(
                (s.pdf - pdf).abs() <= 1e-4 * pdf,
                "{}: {} vs {pdf}",
                case.name,
                s.pdf
            );
            let expected =
                case.bsdf.eval(case.wo, s.wi, TransportMode::Radiance) * s.wi.z.abs() / pdf;
            assert!(
                (s.weight - expected).abs().max_element() <= 1e-4 * expected.max_element() + 1e-7,
                "{}: weight {} vs {expected}",
                case.name,
                s.weight
            );
        }
    }
}

/// Directional albedo ρ(wo) = ∫ f |cos θi| dω twice: by the mean sample weight (Monte Carlo, with
/// its standard error) and by quadrature of `eval` over the lobe-adapted partition.
fn albedo(case: &Case, rng: &mut SplitMix64, n: usize) -> (f64, f64, f64) {
    let weights = (0..n).map(|_| {
        case.bsdf
            .sample(
                case.wo,
                rng.next_f32(),
                rng.next_vec2(),
                TransportMode::Radiance,
            )
            .map_or(0.0, |s| s.weight.x as f64)
    });
    let (mc, se) = mean_and_standard_error(weights.collect::<Vec<_>>().into_iter());
    let quadrature: f64 = case
        .partition()
        .integrate(
            |wi| (case.bsdf.eval(case.wo, wi, TransportMode::Radiance).x * wi.z.abs()) as f64,
            16,
        )
        .iter()
        .sum();
    (mc, se, quadrature)
}

#[test]
fn directional_albedo_never_exceeds_one_and_estimators_agree() {
    // Tolerance: 5 standard errors of the Monte Carlo mean (|z| > 5 has probability 6e-7), plus
    // 2e-3 for the quadrature's discretisation error (midpoint rule, kinked at the horizon).
    let mut rng = SplitMix64::new(0x5eed_0003);
    for case in cases() {
        let (mc, se, quadrature) = albedo(&case, &mut rng, 200_000);
        assert!(
            quadrature <= 1.0 + 2e-3,
            "{}: quadrature albedo {quadrature}",
            case.name
        );
        assert!(mc <= 1.0 + 5.0 * se, "{}: albedo {mc} ± {se}", case.name);
        assert!(
            (mc - quadrature).abs() <= 5.0 * se + 2e-3,
            "{}: Monte Carlo {mc} ± {se} vs quadrature {quadrature}",
            case.name
        );
    }
}

#[test]
fn energy_conserving_glossy_reflects_everything_at_normal_incidence() {
    // Kd + Ks = 1: at normal incidence R(wo) = n, the Phong lobe lies wholly above the surface and
    // its albedo is exactly Ks, so ρ = Kd + Ks = 1. Tolerance as above (5 SE; 2e-3 quadrature).
    let mut rng = SplitMix64::new(0x5eed_0004);
    for ns in [1.0, 30.0, 1.0e4] {
        let case = Case::new("kd+ks=1", glossy(0.4, 0.6, ns), 0.0);
        let (mc, se, quadrature) = albedo(&case, &mut rng, 400_000);
        assert!((mc - 1.0).abs() <= 5.0 * se, "Ns={ns}: {mc} ± {se}");
        assert!(
            (quadrature - 1.0).abs() <= 2e-3,
            "Ns={ns}: quadrature {quadrature}"
        );
    }
    // The diffuse BSDF's albedo is its Kd with zero variance.
    let case = Case::new(
        "diffuse",
        Bsdf::Diffuse(Diffuse::new(Vec3::splat(0.6))),
        33.0,
    );
    let (mc, se, _) = albedo(&case, &mut rng, 10_000);
    assert!((mc - 0.6).abs() < 1e-6 && se < 1e-6);
}

#[test]
fn reflection_is_reciprocal_and_zero_across_the_surface() {
    let mut rng = SplitMix64::new(0x5eed_0005);
    let unit =
        |rng: &mut SplitMix64| crate::sampling::warp::square_to_uniform_sphere(rng.next_vec2());
    for case in cases() {
        for _ in 0..5_000 {
            let (wo, wi) = (unit(&mut rng), unit(&mut rng));
            let a = case.bsdf.eval(wo, wi, TransportMode::Radiance);
            let b = case.bsdf.eval(wi, wo, TransportMode::Importance);
            assert!(
                (a - b).abs().max_element() <= 1e-6 * a.max_element(),
                "{}",
                case.name
            );
            assert!(a.is_finite() && a.min_element() >= 0.0);
            if wo.z * wi.z <= 0.0 {
                assert_eq!(
                    a,
                    Vec3::ZERO,
                    "{}: transmission through an opaque BSDF",
                    case.name
                );
                assert_eq!(case.bsdf.pdf(wo, wi), 0.0);
            }
        }
    }
}

#[test]
fn stiff_phong_lobe_stays_finite_and_peaks_at_the_mirror_direction() {
    let ns = 1.0e4;
    let bsdf = glossy(0.2, 0.7, ns);
    let wo = direction(37.0, 1.1);
    let peak = bsdf.eval(wo, reflect_local(wo), TransportMode::Radiance).x;
    let expected = 0.2 / PI + 0.7 * (ns + 2.0) / (2.0 * PI);
    assert!(
        (peak - expected).abs() < 1e-3 * expected,
        "{peak} vs {expected}"
    );
    let mut rng = SplitMix64::new(0x5eed_0006);
    for _ in 0..50_000 {
        if let Some(s) = bsdf.sample(wo, rng.next_f32(), rng.next_vec2(), TransportMode::Radiance) {
            assert!(s.weight.is_finite() && s.pdf.is_finite() && s.pdf > 0.0);
        }
    }
}

use std::f32::consts::PI;

#[test]
fn mirror_reflects_on_both_sides_with_its_tint() {
    let tint = Vec3::new(0.9, 0.8, 0.5);
    let bsdf = Bsdf::Mirror(Mirror::new(tint));
    for wo in [direction(30.0, 0.4), direction(150.0, 2.0)] {
        let s = bsdf
            .sample(wo, 0.3, Vec2::new(0.2, 0.9), TransportMode::Radiance)
            .unwrap();
        assert!(s.delta && s.pdf == 1.0 && s.weight == tint);
        assert!((s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
        assert_eq!(bsdf.eval(wo, s.wi, TransportMode::Radiance), Vec3::ZERO);
        assert_eq!(bsdf.pdf(wo, s.wi), 0.0);
    }
    assert!(bsdf.has_delta() && !bsdf.has_non_delta() && !bsdf.is_glossy());
}

fn params(illum: u32) -> MaterialParams {
    MaterialParams {
        name: "m".into(),
        illum,
        ..MaterialParams::default()
    }
}

#[test]
fn mtl_parameters_map_to_the_documented_bsdfs() {
    let diffuse = Material::from_params(&params(2)).unwrap();
    assert!(matches!(diffuse.bsdf, Bsdf::Diffuse(d) if d.albedo == Vec3::splat(0.8)));
    assert!(!diffuse.is_emissive());
    let p = MaterialParams {
        kd: Vec3::splat(0.5),
        ks: Vec3::splat(0.3),
        ns: 20.0,
        ke: Vec3::new(1.0, 0.0, 0.0),
        ..params(2)
    };
    let m = Material::from_params(&p).unwrap();
    assert!(matches!(m.bsdf, Bsdf::Glossy(g) if g.exponent == 20.0 && g.ks == Vec3::splat(0.3)));
    assert!(m.is_emissive() && m.bsdf.is_glossy() && m.bsdf.has_non_delta() && !m.bsdf.has_delta());
    for illum in [3, 5] {
        let m = Material::from_params(&MaterialParams {
            ks: Vec3::splat(0.9),
            ..params(illum)
        })
        .unwrap();
        assert!(matches!(m.bsdf, Bsdf::Mirror(r) if r.tint == Vec3::splat(0.9)));
    }
    let m = Material::from_params(&MaterialParams {
        ni: 1.33,
        ..params(7)
    })
    .unwrap();
    assert!(matches!(m.bsdf, Bsdf::Dielectric(d) if d.eta == 1.33));
    assert!(m.bsdf.has_delta() && !m.bsdf.has_non_delta());
}

#[test]
fn mildly_excessive_albedo_is_rescaled_with_a_note() {
    let p = MaterialParams {
        kd: Vec3::new(0.7, 0.5, 0.2),
        ks: Vec3::new(0.4, 0.3, 0.2),
        ns: 10.0,
        ..params(2)
    };
    let (m, note) = Material::from_params_with_note(&p).unwrap();
    let Bsdf::Glossy(g) = m.bsdf else {
        panic!("glossy expected")
    };
    let sum = g.kd + g.ks;
    assert!((sum.x - 1.0).abs() < 1e-6, "red scaled to exactly 1");
    assert_eq!(
        (g.kd.y, g.ks.y, g.kd.z),
        (0.5, 0.3, 0.2),
        "channels within budget untouched"
    );
    assert!((g.kd.x / g.ks.x - 0.7 / 0.4).abs() < 1e-5, "ratio kept");
    assert!(note.is_some_and(|n| n.contains("energy")));
    assert!(Material::from_params_with_note(&params(2))
        .unwrap()
        .1
        .is_none());
}

#[test]
fn absurd_parameters_are_clear_errors() {
    let bad = [
        (
            MaterialParams {
                kd: Vec3::new(-0.1, 0.5, 0.5),
                ..params(2)
            },
            "negative",
        ),
        (
            MaterialParams {
                kd: Vec3::new(f32::NAN, 0.5, 0.5),
                ..params(2)
            },
            "finite",
        ),
        (
            MaterialParams {
                kd: Vec3::splat(1.5),
                ..params(2)
            },
            "at most 1",
        ),
        (
            MaterialParams {
                ks: Vec3::splat(0.5),
                kd: Vec3::splat(0.9),
                ..params(2)
            },
            "exceeds 1",
        ),
        (
            MaterialParams {
                ks: Vec3::splat(0.5),
                kd: Vec3::ZERO,
                ns: -1.0,
                ..params(2)
            },
            "Ns",
        ),
        (
            MaterialParams {
                ks: Vec3::splat(0.5),
                kd: Vec3::ZERO,
                ns: f32::INFINITY,
                ..params(2)
            },
            "Ns",
        ),
        (
            MaterialParams {
                ke: Vec3::new(0.0, -1.0, 0.0),
                ..params(2)
            },
            "Ke",
        ),
        (
            MaterialParams {
                ke: Vec3::splat(f32::INFINITY),
                ..params(2)
            },
            "Ke",
        ),
        (
            MaterialParams {
                ni: 0.0,
                ..params(7)
            },
            "Ni",
        ),
        (
            MaterialParams {
                ni: f32::NAN,
                ..params(7)
            },
            "Ni",
        ),
        (params(3), "Ks"),
        (params(11), "illum"),
    ];
    for (p, needle) in bad {
        let e = Material::from_params(&p).expect_err(needle);
        assert!(e.contains(needle), "{e:?} should mention {needle}");
    }
    // The stiffest lobe the brief asks for is accepted.
    let stiff = MaterialParams {
        ks: Vec3::splat(0.5),
        ns: 1.0e4,
        ..params(2)
    };
    assert!(Material::from_params(&MaterialParams {
        kd: Vec3::splat(0.5),
        ..stiff
    })
    .is_ok());
}

#[test]
fn sample_reads_only_the_inputs_it_declares() {
    // The path tracer draws only the declared inputs; an undeclared one must not change a bit.
    let bsdfs = [
        Bsdf::Diffuse(Diffuse::new(Vec3::splat(0.5))),
        glossy(0.3, 0.5, 20.0),
        Bsdf::Mirror(Mirror::new(Vec3::splat(0.9))),
        Bsdf::Dielectric(Dielectric::new(1.5)),
    ];
    let bits = |s: Option<BsdfSample>| {
        s.map(|s| {
            (
                s.wi.to_array().map(f32::to_bits),
                s.weight.to_array().map(f32::to_bits),
                s.pdf.to_bits(),
                s.delta,
            )
        })
    };
    let mut rng = SplitMix64::new(11);
    for bsdf in bsdfs {
        let inputs = bsdf.sample_inputs();
        for _ in 0..200 {
            let wo = direction(80.0 * rng.next_f32(), 6.0 * rng.next_f32())
                * if rng.next_f32() < 0.5 { 1.0 } else { -1.0 };
            let (u_lobe, u) = (rng.next_f32(), rng.next_vec2());
            let reference = bits(bsdf.sample(wo, u_lobe, u, TransportMode::Radiance));
            let other_lobe = if inputs.lobe { u_lobe } else { rng.next_f32() };
            let other_u = if inputs.direction { u } else { rng.next_vec2() };
            let other = bits(bsdf.sample(wo, other_lobe, other_u, TransportMode::Radiance));
            assert_eq!(
                reference, other,
                "{bsdf:?} reads an input it does not declare"
            );
        }
    }
}
