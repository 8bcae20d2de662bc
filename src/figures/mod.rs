//! The evidence for the sampling layer: the talk's demonstrations, measured.
//!
//! Each demonstration is a library function that returns its numbers (so tests can assert them)
//! and, given an output folder, writes its pictures; [`write_all`] runs them all and writes
//! `figures.md` with every measured number (`radiant figures` calls it).
//!
//! | file | demonstration | error measured against |
//! |---|---|---|
//! | `soft_shadow.rs` | a square light over a floor and an occluder, path traced at equal spp | a 2048-spp `random` render of the same scene |
//! | `zone_plate.rs` | `sin(k r²)` box-filtered at 4 samples per pixel | 32 × 32 midpoint supersampling |
//! | `hemisphere.rs` | 256 cosine-weighted directions: random, Halton, Fibonacci | closed-form moments |
//! | `convergence.rs` | irradiance from a square light, with and without an edge, n = 2^2…2^12 | Lambert's polygon formula |
//! | `cornell.rs` | the Cornell box at 4, 16, 64 spp per sampler | a 2048-spp `random` render of the same box |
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
//! PNG and SVG alike with title, axis labels, ticks and legend (the PNG's text in the embedded
//! DejaVu Sans, see [`plot`]). Left out: error images per pixel, and timing (equal sample count, not equal time,
//! is the talk's comparison).

pub mod convergence;
pub mod cornell;
pub mod hemisphere;
pub mod plot;
pub mod soft_shadow;
pub mod zone_plate;

use crate::error::{Error, Result};
use crate::film::Image;
use crate::integrator::IntegratorKind;
use crate::render::{render, RenderSettings, Silent};
use crate::sampling::SamplerKind;
use crate::scene::Scene;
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

/// Root-mean-square difference of two equally long value lists, `sqrt(mean (a_i − b_i)²)`
/// (over the shorter length; 0 when empty).
pub fn rmse_between(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    let se: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    (se / n as f64).sqrt()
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

/// Runs every demonstration, writes its pictures into `out` (created if missing) and
/// `out/figures.md` with the measured numbers; returns the markdown.
///
/// # Errors
/// The folder or a file cannot be written, or a render fails.
pub fn write_all(out: &Path, progress: &mut dyn FnMut(&str)) -> Result<String> {
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, "cannot create folder", e))?;
    let mut md = String::from(
        "# radiant figures\n\nGenerated by `radiant figures`; every number is measured by the \
         run that wrote this file (see `src/figures/`).\n\n",
    );
    progress("soft shadow");
    let shadow = soft_shadow::soft_shadow_study(&soft_shadow::SoftShadowOptions::default())?;
    shadow.write_pictures(out)?;
    md.push_str(&shadow.markdown());
    progress("zone plate");
    let zone = zone_plate::zone_plate_study(256, zone_plate::SAMPLES_PER_PIXEL);
    zone.write_pictures(out)?;
    md.push_str(&zone.markdown());
    progress("hemisphere samples");
    let hemi = hemisphere::hemisphere_study(hemisphere::POINTS);
    hemi.write_pictures(out)?;
    md.push_str(&hemi.markdown());
    progress("convergence");
    let conv = convergence::convergence_study(&convergence::ConvergenceOptions::default());
    conv.write_pictures(out)?;
    md.push_str(&conv.markdown());
    progress("Cornell box");
    let cornell = cornell::cornell_study(&cornell::CornellOptions::default())?;
    cornell.write_pictures(out)?;
    md.push_str(&cornell.markdown());
    let path = out.join("figures.md");
    std::fs::write(&path, &md).map_err(|e| Error::io(&path, "cannot write", e))?;
    Ok(md)
}

/// A render of `scene` by the path tracer: the mean image and the per-pixel variance of that mean.
///
/// # Errors
/// Invalid settings or a failed render.
pub fn render_path_traced(
    scene: &Scene,
    sampler: SamplerKind,
    seed: u64,
    spp: u32,
    resolution: (u32, u32),
    max_depth: Option<u32>,
) -> Result<(Image, Image)> {
    let settings = RenderSettings {
        integrator: IntegratorKind::Path,
        sampler,
        seed,
        spp: Some(spp),
        resolution: Some(resolution),
        max_depth,
        ..RenderSettings::default()
    };
    let out = render(scene, &settings, &mut Silent)?;
    Ok((out.film.mean(), out.film.variance_of_mean()))
}

/// RMSE at equal sample count: every sampler kind at every spp against one reference.
#[derive(Clone, Debug)]
pub struct EqualSppTable {
    /// Sample counts (columns).
    pub spps: Vec<u32>,
    /// Per kind: RMSE over all pixels and over the masked pixels, one per spp.
    pub rows: Vec<(SamplerKind, Vec<f64>, Vec<f64>)>,
    /// The reference's own RMS standard error over all pixels, `sqrt(mean Var[mean])` (its
    /// samples are independent, so this is an honest estimate); it adds in quadrature to every
    /// RMSE in the table.
    pub reference_error: f64,
    /// The same over the masked pixels.
    pub reference_error_masked: f64,
    /// The renders, `(kind, spp, image)`.
    pub images: Vec<(SamplerKind, u32, Image)>,
}

/// Renders `scene` with every kind at every spp in `spps` (seed 0) and measures RMSE against
/// `reference` (whose per-pixel variance of the mean is `reference_variance`), over all pixels
/// and over `mask`.
///
/// # Errors
/// A failed render.
pub fn equal_spp_table(
    scene: &Scene,
    reference: &Image,
    reference_variance: &Image,
    spps: &[u32],
    max_depth: Option<u32>,
    mask: &[bool],
) -> Result<EqualSppTable> {
    let resolution = (reference.width(), reference.height());
    let mut rows = Vec::new();
    let mut images = Vec::new();
    for &kind in SamplerKind::ALL {
        let (mut all, mut masked) = (Vec::new(), Vec::new());
        for &spp in spps {
            let (image, _) = render_path_traced(scene, kind, 0, spp, resolution, max_depth)?;
            all.push(masked_rmse(&image, reference, None).unwrap_or(f64::NAN));
            masked.push(masked_rmse(&image, reference, Some(mask)).unwrap_or(f64::NAN));
            images.push((kind, spp, image));
        }
        rows.push((kind, all, masked));
    }
    let zero = Image::from_fn(resolution.0, resolution.1, |_| glam::Vec3::ZERO);
    // mean over channels of Var, then the root: masked_rmse of sqrt(Var) against zero would take
    // the root per pixel first, so square-sum the variances directly.
    let rms_error = |mask: Option<&[bool]>| {
        let sd = Image::from_fn(resolution.0, resolution.1, |i| {
            reference_variance.pixels()[i]
                .max(glam::Vec3::ZERO)
                .powf(0.5)
        });
        masked_rmse(&sd, &zero, mask).unwrap_or(f64::NAN)
    };
    Ok(EqualSppTable {
        spps: spps.to_vec(),
        rows,
        reference_error: rms_error(None),
        reference_error_masked: rms_error(Some(mask)),
        images,
    })
}

impl EqualSppTable {
    /// `<stem>-reference.png` and `<stem>-<sampler>-<spp>spp.png` (sRGB previews) into `out`.
    ///
    /// # Errors
    /// A file cannot be written.
    pub fn write_pictures(&self, out: &Path, stem: &str, reference: &Image) -> Result<()> {
        crate::film::write_png_preview(&out.join(format!("{stem}-reference.png")), reference)?;
        for (kind, spp, image) in &self.images {
            crate::film::write_png_preview(
                &out.join(format!("{stem}-{}-{spp}spp.png", kind.name())),
                image,
            )?;
        }
        Ok(())
    }

    /// The RMSE of `kind` at `spp` (all pixels, masked pixels).
    pub fn rmse(&self, kind: SamplerKind, spp: u32) -> Option<(f64, f64)> {
        let column = self.spps.iter().position(|&s| s == spp)?;
        let row = self.rows.iter().find(|r| r.0 == kind)?;
        Some((*row.1.get(column)?, *row.2.get(column)?))
    }

    /// The table as markdown: one row per sampler, RMSE (all pixels) then, when `mask_name` is
    /// given, RMSE (masked) per spp; then the ratios random / kind.
    pub fn markdown(&self, mask_name: Option<&str>) -> String {
        let mut header = vec!["sampler".to_string()];
        header.extend(self.spps.iter().map(|s| format!("{s} spp")));
        if let Some(name) = mask_name {
            header.extend(self.spps.iter().map(|s| format!("{s} spp, {name}")));
        }
        let columns = header.len() - 1;
        let mut rows: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|(k, all, masked)| {
                let mut r = vec![k.name().to_string()];
                r.extend(all.iter().chain(masked).take(columns).map(|&e| sci(e)));
                r
            })
            .collect();
        let random = self.rows.first();
        for (k, all, masked) in self.rows.iter().skip(1) {
            if let Some((_, ra, rm)) = random {
                let mut r = vec![format!("random / {}", k.name())];
                r.extend(
                    ra.iter()
                        .zip(all)
                        .chain(rm.iter().zip(masked))
                        .take(columns)
                        .map(|(a, b)| format!("{:.2}", a / b)),
                );
                rows.push(r);
            }
        }
        let mut s = markdown_table(&header, &rows);
        let masked = mask_name.map_or(String::new(), |name| {
            format!(", {} ({name})", sci(self.reference_error_masked))
        });
        let _ = writeln!(
            s,
            "\nReference RMS standard error: {} (all pixels){masked}; it adds in quadrature to \
             every entry.\n",
            sci(self.reference_error),
        );
        s
    }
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
