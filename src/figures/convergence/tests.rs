//! Tests of the convergence study: the closed forms agree with each other and with the
//! estimator's expectation, and the measured rates are those QMC theory predicts.

use super::*;

#[test]
fn lambert_formula_matches_the_parallel_rectangle_form_factor() {
    // The receiver splits the 1 × 1 light into four corner rectangles; their irradiances add.
    let setup = SquareLightSetup::standard().unwrap();
    let (x, z) = (setup.receiver.x, setup.receiver.z);
    let h = setup.corners[0].y - setup.receiver.y;
    let corner = |w: f64, l: f64| parallel_rectangle_irradiance(w, l, h, setup.le);
    let sum = corner(0.5 - x, 0.5 - z)
        + corner(0.5 + x, 0.5 - z)
        + corner(0.5 - x, 0.5 + z)
        + corner(0.5 + x, 0.5 + z);
    let lambert = setup.closed_form(Integrand::Unoccluded);
    assert!(
        (sum - lambert).abs() < 1e-12 * lambert,
        "{sum} vs {lambert}"
    );
}

#[test]
fn blocker_visibility_agrees_with_the_clipped_polygon() {
    // Points of the light are blocked exactly when they fall outside the visible part: checked on
    // a grid over the light, against a point-in-convex-polygon test of the clipped polygon.
    let setup = SquareLightSetup::standard().unwrap();
    let x = setup.receiver;
    let visible = setup.blocker.visible_part(x, &setup.corners);
    assert!(visible.len() >= 3 && visible.len() <= 5);
    let inside = |p: DVec3| {
        (0..visible.len()).all(|i| {
            let (a, b) = (visible[i], visible[(i + 1) % visible.len()]);
            // Counter-clockwise seen from below = clockwise seen from +y: the interior is on the
            // same side of every edge, which the first edge fixes.
            let e = (b - a).cross(p - a).y;
            let e0 = (visible[1] - visible[0])
                .cross(visible[2] - visible[0])
                .y
                .signum();
            e * e0 >= -1e-12
        })
    };
    let mut seen = 0;
    for i in 0..64 {
        for j in 0..64 {
            let p = DVec3::new(
                -0.5 + (i as f64 + 0.5) / 64.0,
                1.0,
                -0.5 + (j as f64 + 0.5) / 64.0,
            );
            let blocked = setup.blocker.blocks(x, p);
            assert_eq!(blocked, !inside(p), "point {p}");
            seen += !blocked as usize;
        }
    }
    // The edge crosses the light: both sides are non-empty.
    assert!(seen > 500 && seen < 64 * 64 - 500, "{seen} visible");
}

#[test]
fn random_estimates_are_unbiased_for_both_closed_forms() {
    // Mean of 32 × 4096 random summands within 5 standard errors of the closed form.
    let setup = SquareLightSetup::standard().unwrap();
    let sampler = Sampler::new(SamplerKind::Random, 3, (32, 1));
    let mut sums = [Vec::new(), Vec::new()];
    for r in 0..32 {
        for i in 0..4096 {
            let mut s = sampler.pixel_sample(r, 0, i);
            s.seek(dim::bounce(0) + dim::LIGHT_POSITION);
            let f = setup.summands(s.next_2d());
            sums[0].push(f[0]);
            sums[1].push(f[1]);
        }
    }
    for (j, values) in sums.iter().enumerate() {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let truth = setup.closed_form(Integrand::ALL[j]);
        assert!(
            (mean - truth).abs() < 5.0 * (var / n).sqrt(),
            "{}: {mean} vs {truth}",
            Integrand::ALL[j].name()
        );
    }
}

/// Tolerances, from the spread of the fitted slopes over seeds 0..8 (`slope_spread_over_seeds`):
/// random −0.48…−0.56 (sd ≈ 0.025; also the theory: each RMSE from R = 32 replicates has a
/// relative sd of 1/sqrt(2R) = 0.125, which over n = 2^2…2^12 gives a slope sd of
/// 0.125/sqrt(110 ln²2) = 0.017 for independent points), so ±0.1 is 4 sd. On the smooth
/// integrand sobol measured −1.16…−1.20 (bound −1.0), jittered, halton and lattice −0.81…−0.93
/// (sd ≤ 0.04; bound −0.7, ≥ 3 sd away, and 8 random sd steeper than −0.5). They stay short of
/// n^−1 (and sobol short of n^−1.5) because the square-root triangle warp has an unbounded
/// derivative at one corner and the light choice cuts u_x at 1/2. On the edge every quasi-random
/// kind measured −0.69…−0.83 (bound −0.6).
const RANDOM_TOLERANCE: f64 = 0.1;

#[test]
fn random_converges_like_one_over_root_n_and_quasi_random_faster() {
    let study = convergence_study(&ConvergenceOptions::default());
    let slope = |k, i| study.curve(k, i).unwrap().fit.unwrap().slope;
    for integrand in Integrand::ALL {
        let random = slope(SamplerKind::Random, integrand);
        assert!(
            (random + 0.5).abs() < RANDOM_TOLERANCE,
            "random on {}: slope {random}",
            integrand.name()
        );
    }
    for &kind in &SamplerKind::ALL[1..] {
        let bound = if kind == SamplerKind::Sobol {
            -1.0
        } else {
            -0.7
        };
        let s = slope(kind, Integrand::Unoccluded);
        assert!(
            s < bound,
            "{} on the smooth integrand: slope {s}",
            kind.name()
        );
    }
    // (b) edge: never worse than random — a steeper slope, and the RMSE at every n at most
    // random's times 1.5 (random's RMSE estimate has relative sd 0.125; 1.5 is 4 sd).
    let random = study.curve(SamplerKind::Random, Integrand::Edge).unwrap();
    for &kind in &SamplerKind::ALL[1..] {
        let c = study.curve(kind, Integrand::Edge).unwrap();
        let s = c.fit.unwrap().slope;
        assert!(s < -0.6, "{} on the edge: slope {s}", kind.name());
        for (p, q) in c.points.iter().zip(&random.points) {
            assert!(
                p.1 <= 1.5 * q.1,
                "{} on the edge at n = {}: {} vs random {}",
                kind.name(),
                p.0,
                p.1,
                q.1
            );
        }
    }
}

/// The spread of the fitted slopes over seeds (the tolerances above were checked against it):
/// `cargo test --release --lib figures::convergence -- --ignored --nocapture`.
#[test]
#[ignore]
fn slope_spread_over_seeds() {
    for seed in 0..8 {
        let study = convergence_study(&ConvergenceOptions {
            seed,
            ..ConvergenceOptions::default()
        });
        let line: Vec<String> = study
            .curves
            .iter()
            .map(|c| format!("{:.2}", c.fit.unwrap().slope))
            .collect();
        eprintln!("seed {seed}: {}", line.join(" "));
    }
}
