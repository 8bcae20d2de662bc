//! The evidence for the sampling layer: the talk's demonstrations, measured.
//!
//! Each demonstration is a library function that returns its numbers (so tests can assert them)
//! and, given an output folder, writes its pictures; [`write_all`] runs them all and writes
//! `figures.md` with every measured number (`radiant figures` calls it).
//!
//! | file | demonstration | error measured against |
//! |---|---|---|
//! | `soft_shadow.rs` | a square light over a floor and an occluder, path traced at equal spp | a 1024-spp render of the same scene |
//! | `zone_plate.rs` | `sin(k r²)` box-filtered at 4 samples per pixel | 32 × 32 midpoint supersampling |
//! | `hemisphere.rs` | 256 cosine-weighted directions: random, Halton, Fibonacci | closed-form moments |
//! | `convergence.rs` | irradiance from a square light, with and without an edge, n = 2^2…2^12 | Lambert's polygon formula |
//! | `cornell.rs` | the Cornell box at 4, 16, 64 spp per sampler | a long render of the same box |
//!
//! Error measure: root-mean-square error, `RMSE = sqrt(mean (estimate − truth)²)`, over pixels
//! (images) or over independent randomisations (the convergence study, where every replicate is
//! one pixel's scramble). Convergence rates are least-squares slopes of `ln RMSE` on `ln n`
//! ([`fit_log_log`]) with the slope's standard error from the residuals.
//!
//! Decisions: every point set comes from the renderer's own [`crate::sampling::Sampler`] (same
//! dimensions as the path tracer), and the light integrands use the real
//! [`crate::light::Light::sample_li`], so the figures measure what the renderer does, not a
//! separate model of it. Pictures are PNG (the `png` crate); plots are drawn with `plotters`:
//! PNG without text (its bitmap backend has no font without extra dependencies) and SVG with
//! axis labels. Left out: error images per pixel, and timing (equal sample count, not equal time,
//! is the talk's comparison).

pub mod convergence;
//TMP pub mod cornell;
//TMP pub mod hemisphere;
pub mod plot;
//TMP pub mod soft_shadow;
//TMP pub mod zone_plate;

use crate::error::{Error, Result};
use crate::film::Image;
use std::fmt::Write as _;
use std::path::Path;

/// A straight-line fit `ln y = intercept + slope · ln x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogLogFit {
    /// Slope of the fitted line (the convergence rate when x = n, y = RMSE).
    pub slope: f64,
    /// Intercept, `ln y` at x = 1.
    pub intercept: f64,
    /// Standard error of the slope, `sqrt(Σ r² / (m − 2) / Σ (ln x − mean)²)` for m points.
    pub slope_standard_error: f64,
}

/// Least-squares fit of `ln y` against `ln x` over the points with positive finite x and y;
/// `None` with fewer than three such points or all x equal.
pub fn fit_log_log(points: &[(f64, f64)]) -> Option<LogLogFit> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let m = logs.len();
    if m < 3 {
        return None;
    }
    let mean_x = logs.iter().map(|p| p.0).sum::<f64>() / m as f64;
    let mean_y = logs.iter().map(|p| p.1).sum::<f64>() / m as f64;
    let sxx: f64 = logs.iter().map(|p| (p.0 - mean_x).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = logs.iter().map(|p| (p.0 - mean_x) * (p.1 - mean_y)).sum();
    let slope = sxy / sxx;
    let intercept = mean_y - slope * mean_x;
    let residual: f64 = logs
        .iter()
        .map(|p| (p.1 - intercept - slope * p.0).powi(2))
        .sum();
    Some(LogLogFit {
        slope,
        intercept,
        slope_standard_error: (residual / (m - 2) as f64 / sxx).sqrt(),
    })
}

/// Root-mean-square of `estimate − truth` over the estimates: `sqrt(mean (e_i − truth)²)`;
/// 0 for no estimates.
pub fn rmse_about(estimates: &[f64], truth: f64) -> f64 {
    if estimates.is_empty() {
        return 0.0;
    }
    let se: f64 = estimates.iter().map(|e| (e - truth).powi(2)).sum();
    (se / estimates.len() as f64).sqrt()
}

/// RMS error over the channel values of the pixels where `mask` is true (all pixels for `None`);
/// `None` when the sizes differ or the mask selects nothing.
pub fn masked_rmse(image: &Image, reference: &Image, mask: Option<&[bool]>) -> Option<f64> {
    if (image.width(), image.height()) != (reference.width(), reference.height()) {
        return None;
    }
    let mut se = 0.0f64;
    let mut count = 0usize;
    for (i, (a, b)) in image.pixels().iter().zip(reference.pixels()).enumerate() {
        if mask.is_some_and(|m| !m.get(i).copied().unwrap_or(false)) {
            continue;
        }
        let d = (*a - *b).as_dvec3();
        se += d.dot(d);
        count += 3;
    }
    (count > 0).then(|| (se / count as f64).sqrt())
}

/// Writes 8-bit RGB `pixels` (row-major, `3·width·height` bytes, display values: no transfer
/// function applied) as a PNG at `path`.
///
/// # Errors
/// A buffer of the wrong size, or the file cannot be written.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<()> {
    let image_error = |message: String| Error::Image {
        path: path.to_path_buf(),
        message,
    };
    if pixels.len() != 3 * width as usize * height as usize {
        return Err(image_error(format!(
            "{} bytes for a {width}x{height} RGB image",
            pixels.len()
        )));
    }
    let mut encoded = Vec::new();
    {
        let mut encoder = ::png::Encoder::new(&mut encoded, width, height);
        encoder.set_color(::png::ColorType::Rgb);
        encoder.set_depth(::png::BitDepth::Eight);
        let mut writer = encoder
            .write_header()
            .map_err(|e| image_error(e.to_string()))?;
        writer
            .write_image_data(pixels)
            .map_err(|e| image_error(e.to_string()))?;
        writer.finish().map_err(|e| image_error(e.to_string()))?;
    }
    std::fs::write(path, encoded).map_err(|e| Error::io(path, "cannot write PNG", e))
}

/// Formats a number for the tables: 4 significant digits in scientific notation.
pub(crate) fn sci(v: f64) -> String {
    format!("{v:.3e}")
}

/// A markdown table from a header row and body rows.
pub(crate) fn markdown_table(header: &[String], rows: &[Vec<String>]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| {} |", header.join(" | "));
    let _ = writeln!(s, "|{}", "---|".repeat(header.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_log_fit_recovers_a_power_law_exactly() {
        let points: Vec<(f64, f64)> = (2..=12)
            .map(|k| {
                let n = (1u32 << k) as f64;
                (n, 3.0 * n.powf(-0.75))
            })
            .collect();
        let fit = fit_log_log(&points).unwrap();
        assert!((fit.slope + 0.75).abs() < 1e-12);
        assert!((fit.intercept - 3f64.ln()).abs() < 1e-12);
        assert!(fit.slope_standard_error < 1e-12);
        assert!(fit_log_log(&points[..2]).is_none());
        assert!(fit_log_log(&[(1.0, 1.0), (1.0, 2.0), (1.0, 3.0)]).is_none());
    }

    #[test]
    fn masked_rmse_counts_only_selected_pixels() {
        let a = Image::from_fn(2, 1, |i| glam::Vec3::splat(i as f32));
        let b = Image::from_fn(2, 1, |_| glam::Vec3::ZERO);
        assert_eq!(masked_rmse(&a, &b, Some(&[true, false])), Some(0.0));
        assert_eq!(masked_rmse(&a, &b, Some(&[false, true])), Some(1.0));
        assert_eq!(masked_rmse(&a, &b, Some(&[false, false])), None);
        let full = masked_rmse(&a, &b, None).unwrap();
        assert!((full - a.rmse(&b).unwrap()).abs() < 1e-12);
    }
}
