//! Power laws on log-log curves: the fitted convergence rate, and interpolation between snapshots.
//!
//! Error against time follows e(t) ≈ C·t^α (α = −1/2 for Monte Carlo RMSE, steeper for QMC on
//! smooth integrands, −1 for MSE-like quantities such as relMSE under Monte Carlo). The slope α
//! is the ordinary least-squares fit of ln e against ln t:
//!
//!   α = Σ (x_i − x̄)(y_i − ȳ) / Σ (x_i − x̄)²,  x = ln t, y = ln e.
//!
//! Between snapshots the curve is interpolated linearly in (ln t, ln e), i.e. as a power law
//! through the two neighbours. Nothing is extrapolated: outside the measured range the answer is
//! `None` ("not reached" in the summary).

/// A fitted power law e = exp(intercept) · t^slope.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerLawFit {
    /// Exponent α (the log-log slope).
    pub slope: f64,
    /// ln C.
    pub intercept: f64,
    /// Points used (positive and finite in both coordinates).
    pub points: usize,
}

/// Least-squares fit of ln y against ln x over the points with x, y positive and finite; `None`
/// with fewer than two such points or when all x coincide.
pub fn fit_power_law(points: &[(f64, f64)]) -> Option<PowerLawFit> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if logs.len() < 2 {
        return None;
    }
    let n = logs.len() as f64;
    let mx = logs.iter().map(|p| p.0).sum::<f64>() / n;
    let my = logs.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 1e-300 {
        return None;
    }
    let slope = sxy / sxx;
    Some(PowerLawFit {
        slope,
        intercept: my - slope * mx,
        points: logs.len(),
    })
}

fn positive(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
}

/// The error at time `t`, interpolated as a power law between the two snapshots around it;
/// `points` are (time, error) in increasing time. `None` outside the measured times.
pub fn error_at(points: &[(f64, f64)], t: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points.iter().copied().filter(positive).collect();
    if !(t > 0.0) {
        return None;
    }
    pts.windows(2).find_map(|w| {
        let ((t0, e0), (t1, e1)) = (w[0], w[1]);
        if t0 <= t && t <= t1 {
            if t1 == t0 {
                return Some(e0);
            }
            let s = (t.ln() - t0.ln()) / (t1.ln() - t0.ln());
            Some((e0.ln() + s * (e1.ln() - e0.ln())).exp())
        } else {
            None
        }
    })
}

/// When the error first falls to `target`, interpolated as a power law between the snapshots
/// on either side of the crossing; `points` are (time, error) in increasing time.
///
/// Returns `Reached::Before(t₀)` when the first snapshot is already at or below the target (the
/// crossing happened earlier than anything measured), `Reached::At(t)` for an interpolated
/// crossing, and `Reached::Not` when no snapshot gets there.
pub fn time_to_reach(points: &[(f64, f64)], target: f64) -> Reached {
    let pts: Vec<(f64, f64)> = points.iter().copied().filter(positive).collect();
    let Some(&(t0, e0)) = pts.first() else {
        return Reached::Not;
    };
    if e0 <= target {
        return Reached::Before(t0);
    }
    for w in pts.windows(2) {
        let ((ta, ea), (tb, eb)) = (w[0], w[1]);
        if ea > target && eb <= target {
            let s = (target.ln() - ea.ln()) / (eb.ln() - ea.ln());
            return Reached::At((ta.ln() + s * (tb.ln() - ta.ln())).exp());
        }
    }
    Reached::Not
}

/// Outcome of [`time_to_reach`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reached {
    /// Already at or below the target at the first snapshot, taken at this time.
    Before(f64),
    /// Reached at this (interpolated) time.
    At(f64),
    /// Not reached within the measured run.
    Not,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_known_slope_exactly_and_under_noise() {
        let exact: Vec<(f64, f64)> = (0..7)
            .map(|i| {
                let t = 0.5 * 2f64.powi(i);
                (t, 3.0 * t.powf(-0.75))
            })
            .collect();
        let f = fit_power_law(&exact).unwrap();
        assert!((f.slope + 0.75).abs() < 1e-12 && (f.intercept - 3f64.ln()).abs() < 1e-12);
        assert_eq!(f.points, 7);
        // Multiplicative noise of ±5 % (a fixed ±pattern): the slope moves by less than the
        // noise's log amplitude over the log range, 2·ln(1.05)/ln(64) ≈ 0.023.
        let noisy: Vec<(f64, f64)> = exact
            .iter()
            .enumerate()
            .map(|(i, &(t, e))| (t, e * if i % 2 == 0 { 1.05 } else { 0.95 }))
            .collect();
        let g = fit_power_law(&noisy).unwrap();
        assert!((g.slope + 0.75).abs() < 0.023, "{}", g.slope);
    }

    #[test]
    fn fit_ignores_unusable_points_and_refuses_degenerate_input() {
        let pts = [
            (1.0, 1.0),
            (f64::NAN, 2.0),
            (2.0, 0.5),
            (4.0, 0.0),
            (4.0, 0.25),
        ];
        let f = fit_power_law(&pts).unwrap();
        assert!((f.slope + 1.0).abs() < 1e-12);
        assert_eq!(f.points, 3);
        assert!(fit_power_law(&[(1.0, 1.0)]).is_none());
        assert!(fit_power_law(&[(1.0, 1.0), (1.0, 2.0)]).is_none());
    }

    #[test]
    fn interpolation_is_exact_on_a_power_law_and_refuses_to_extrapolate() {
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&t: &f64| (t, 0.2 * t.powf(-0.5)))
            .collect();
        let e = error_at(&pts, 3.0).unwrap();
        assert!((e - 0.2 * 3f64.powf(-0.5)).abs() < 1e-12);
        assert!(error_at(&pts, 0.5).is_none() && error_at(&pts, 9.0).is_none());
        // Time to reach e = 0.2·t^-0.5 ⇒ t = (0.2/e)².
        match time_to_reach(&pts, 0.1) {
            Reached::At(t) => assert!((t - 4.0).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
        match time_to_reach(&pts, 0.09) {
            Reached::At(t) => assert!((t - (0.2f64 / 0.09).powi(2)).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
        assert_eq!(time_to_reach(&pts, 0.3), Reached::Before(1.0));
        assert_eq!(time_to_reach(&pts, 0.01), Reached::Not);
        assert_eq!(time_to_reach(&[], 0.01), Reached::Not);
    }
}
