//! Error of an image against a reference, and the error a film predicts for itself.
//!
//! Over the N = 3·pixels channel values v_i of the image and r_i of the reference:
//!
//! - RMSE = √( (1/N) Σ (v_i − r_i)² ), the "RMS error" of `oiiotool --diff` (checked against it in
//!   the integration tests), computed by [`Image::rmse`];
//! - RMSE without emitters: the same over the pixels outside an [`EmitterMask`] only. On the
//!   Cornell box most of the squared error of a converged path-traced image sits on the directly
//!   visible light and its one-pixel border (anti-aliasing of an 18 : 0.2 edge), which says
//!   nothing about light transport;
//! - relMSE = (1/N) Σ (v_i − r_i)² / (r_i² + 0.01), which weighs dark and bright regions alike;
//! - mean signed error (1/N) Σ (v_i − r_i) (bias shows here, noise averages out), and the largest
//!   |v_i − r_i|.
//!
//! NaN or infinite values are counted, never skipped: a snapshot holding one is a failure, and the
//! sums above become NaN rather than a finite number that hides it.
//!
//! Without a reference, [`estimate_from_film`] reports what the film's spread over passes
//! predicts: E\[(Ī − μ)²\] = Var\[Ī\] for an unbiased estimator, with Var\[Ī\] from
//! [`Film::variance_of_mean`]. That estimate treats passes as independent; for quasi-Monte Carlo
//! samplers they are not (that is their point), so it overstates their error: an upper bound in
//! practice, never a measurement of the QMC gain. Signed and maximum errors need a reference and
//! are absent then.

use super::mask::EmitterMask;
use crate::error::{Error, Result};
use crate::film::{Film, Image};

/// The floor added to r² in relMSE, so that black reference pixels do not divide by zero.
pub const REL_MSE_EPSILON: f64 = 0.01;

/// Where an [`ErrorMetrics`] comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorSource {
    /// Measured against a reference image.
    Reference,
    /// Predicted from the film's own variance over passes (no reference given).
    PassVariance,
}

impl ErrorSource {
    /// Name in the CSV and the summary.
    pub fn name(self) -> &'static str {
        match self {
            ErrorSource::Reference => "reference",
            ErrorSource::PassVariance => "pass-variance",
        }
    }
}

/// Errors of one image (one snapshot).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorMetrics {
    /// RMS error over all channel values.
    pub rmse: f64,
    /// RMS error over the channel values of pixels outside the emitter mask.
    pub rmse_no_emitter: f64,
    /// mean((v − r)² / (r² + 0.01)).
    pub rel_mse: f64,
    /// mean(v − r); `None` without a reference.
    pub mean_signed_error: Option<f64>,
    /// max |v − r|; `None` without a reference.
    pub max_error: Option<f64>,
    /// Channel values of the image that are NaN or infinite (any is a failure).
    pub non_finite: usize,
    /// How the numbers were obtained.
    pub source: ErrorSource,
}

impl ErrorMetrics {
    /// True when the image held NaN or Inf: the snapshot failed and its numbers mean nothing.
    pub fn is_failure(&self) -> bool {
        self.non_finite > 0
    }
}

/// Number of NaN or infinite channel values of `image`.
pub fn non_finite_values(image: &Image) -> usize {
    image
        .pixels()
        .iter()
        .flat_map(|p| p.to_array())
        .filter(|v| !v.is_finite())
        .count()
}

fn check_sizes(image: &Image, other: &Image, mask: &EmitterMask, what: &str) -> Result<()> {
    let size = (image.width(), image.height());
    if size != (other.width(), other.height()) || size != mask.resolution() {
        return Err(Error::Settings(format!(
            "cannot compare a {}x{} image with a {}x{} {what} and a {}x{} emitter mask",
            size.0,
            size.1,
            other.width(),
            other.height(),
            mask.resolution().0,
            mask.resolution().1
        )));
    }
    Ok(())
}

/// √(se / n), or NaN when no value lies outside the mask (there is nothing to measure).
fn masked_rms(se: f64, n: usize) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        (se / n as f64).sqrt()
    }
}

/// The errors of `image` against `reference`; `mask` marks the pixels that see an emitter.
///
/// # Errors
/// The image, reference and mask differ in size, or the reference itself holds NaN/Inf (then no
/// comparison against it means anything).
pub fn compare(image: &Image, reference: &Image, mask: &EmitterMask) -> Result<ErrorMetrics> {
    check_sizes(image, reference, mask, "reference")?;
    let bad_reference = non_finite_values(reference);
    if bad_reference > 0 {
        return Err(Error::Settings(format!(
            "the reference holds {bad_reference} NaN/Inf channel values"
        )));
    }
    let rmse = image.rmse(reference).unwrap_or(f64::NAN);
    let (mut se_outside, mut n_outside) = (0.0f64, 0usize);
    let (mut rel, mut signed, mut max) = (0.0f64, 0.0f64, 0.0f64);
    for (i, (v, r)) in image.pixels().iter().zip(reference.pixels()).enumerate() {
        let outside = !mask.is_emitter(i);
        for (v, r) in v.to_array().into_iter().zip(r.to_array()) {
            let (v, r) = (v as f64, r as f64);
            let d = v - r;
            if outside {
                se_outside += d * d;
                n_outside += 1;
            }
            rel += d * d / (r * r + REL_MSE_EPSILON);
            signed += d;
            // f64::max would drop a NaN; keep it visible.
            max = if d.abs() > max || d.is_nan() {
                d.abs()
            } else {
                max
            };
        }
    }
    let n = (image.pixels().len() * 3).max(1) as f64;
    Ok(ErrorMetrics {
        rmse,
        rmse_no_emitter: masked_rms(se_outside, n_outside),
        rel_mse: rel / n,
        mean_signed_error: Some(signed / n),
        max_error: Some(max),
        non_finite: non_finite_values(image),
        source: ErrorSource::Reference,
    })
}

/// The errors `film` predicts for its own mean from the spread of its passes (no reference): the
/// variance of the mean stands in for the squared error (see the module doc for when this is an
/// overestimate). The relMSE denominator uses the film's own mean.
///
/// # Errors
/// The film and mask differ in size.
pub fn estimate_from_film(film: &Film, mask: &EmitterMask) -> Result<ErrorMetrics> {
    let mean = film.mean();
    let var = film.variance_of_mean();
    check_sizes(&mean, &var, mask, "variance image")?;
    let (mut se, mut se_outside, mut n_outside, mut rel) = (0.0f64, 0.0f64, 0usize, 0.0f64);
    for (i, (m, v)) in mean.pixels().iter().zip(var.pixels()).enumerate() {
        let outside = !mask.is_emitter(i);
        for (m, v) in m.to_array().into_iter().zip(v.to_array()) {
            let (m, v) = (m as f64, v as f64);
            se += v;
            if outside {
                se_outside += v;
                n_outside += 1;
            }
            rel += v / (m * m + REL_MSE_EPSILON);
        }
    }
    let n = (mean.pixels().len() * 3).max(1) as f64;
    Ok(ErrorMetrics {
        rmse: (se / n).sqrt(),
        rmse_no_emitter: masked_rms(se_outside, n_outside),
        rel_mse: rel / n,
        mean_signed_error: None,
        max_error: None,
        non_finite: non_finite_values(&mean),
        source: ErrorSource::PassVariance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn image(values: &[f32]) -> Image {
        Image::from_fn(values.len() as u32, 1, |i| Vec3::splat(values[i]))
    }

    #[test]
    fn metrics_match_their_definitions_on_a_hand_computed_case() {
        let reference = image(&[0.0, 1.0, 10.0, 0.5]);
        let img = image(&[0.1, 0.8, 13.0, 0.5]);
        // Pixel 2 is the "emitter".
        let mask =
            EmitterMask::from_direct_hits(4, 1, vec![false, false, true, false], false).unwrap();
        let m = compare(&img, &reference, &mask).unwrap();
        let d: [f64; 4] = [0.1f32 as f64, 0.8f32 as f64 - 1.0, 3.0, 0.0];
        let r: [f64; 4] = [0.0, 1.0, 10.0, 0.5];
        let se: f64 = d.iter().map(|d| d * d).sum();
        assert!((m.rmse - (se / 4.0).sqrt()).abs() < 1e-6);
        let se_out = d[0] * d[0] + d[1] * d[1];
        assert!((m.rmse_no_emitter - (se_out / 3.0).sqrt()).abs() < 1e-6);
        let rel: f64 = d
            .iter()
            .zip(r)
            .map(|(d, r)| d * d / (r * r + 0.01))
            .sum::<f64>()
            / 4.0;
        assert!((m.rel_mse - rel).abs() < 1e-6);
        assert!((m.mean_signed_error.unwrap() - d.iter().sum::<f64>() / 4.0).abs() < 1e-6);
        assert!((m.max_error.unwrap() - 3.0).abs() < 1e-6);
        assert!(!m.is_failure());
    }

    #[test]
    fn a_nan_or_inf_snapshot_is_a_failure_and_is_not_averaged_away() {
        let reference = image(&[1.0, 1.0, 1.0]);
        let mask = EmitterMask::from_direct_hits(3, 1, vec![false; 3], false).unwrap();
        for bad in [f32::NAN, f32::INFINITY] {
            let img = image(&[1.0, bad, 1.0]);
            let m = compare(&img, &reference, &mask).unwrap();
            assert!(m.is_failure());
            assert_eq!(m.non_finite, 3);
            assert!(!m.rmse.is_finite() && !m.rel_mse.is_finite(), "{m:?}");
            assert!(!m.max_error.unwrap().is_finite());
        }
        // A broken reference is an error, not a metric.
        assert!(compare(&reference, &image(&[1.0, f32::NAN, 1.0]), &mask).is_err());
    }

    #[test]
    fn sizes_must_agree() {
        let mask = EmitterMask::from_direct_hits(3, 1, vec![false; 3], false).unwrap();
        assert!(compare(&image(&[1.0; 3]), &image(&[1.0; 2]), &mask).is_err());
        assert!(compare(&image(&[1.0; 2]), &image(&[1.0; 2]), &mask).is_err());
    }

    #[test]
    fn film_estimate_is_the_variance_of_the_mean() {
        // One pixel, passes {1, 2, 4}: Var[Ī] = (7/3)/3 = 7/9 per channel.
        let mut film = Film::new(1, 1);
        for v in [1.0f32, 2.0, 4.0] {
            use rayon::prelude::*;
            film.rows_mut().for_each(|mut r| r.add(0, Vec3::splat(v)));
            film.finish_passes(1);
        }
        let mask = EmitterMask::from_direct_hits(1, 1, vec![false], false).unwrap();
        let m = estimate_from_film(&film, &mask).unwrap();
        assert!((m.rmse - (7.0f64 / 9.0).sqrt()).abs() < 1e-6);
        assert!((m.rmse_no_emitter - m.rmse).abs() < 1e-12);
        let mean = 7.0 / 3.0;
        assert!((m.rel_mse - (7.0 / 9.0) / (mean * mean + 0.01)).abs() < 1e-6);
        assert_eq!(m.source, ErrorSource::PassVariance);
        assert!(m.mean_signed_error.is_none() && m.max_error.is_none());
    }
}
