//! Anti-aliasing a zone plate at a few samples per pixel.
//!
//! The image is the analytic function `f(x, y) = ½ + ½ sin(k r²)` on the film plane, r the
//! distance in pixels from the film's centre, `k = 2π / W` for a W-pixel-wide film: the local
//! frequency `k r / π` grows from 0 to 1 cycle per pixel at the edge midpoints (Nyquist is
//! reached at r = W/4), so the outer rings alias. A pixel's value is the box-filtered integral of
//! f over the pixel, estimated with `spp` film points from the renderer's sampler (the film pair
//! of dimensions, exactly as `render` draws them); no ray is traced.
//!
//! Reference: the midpoint rule on a 32 × 32 grid in every pixel. Its error for a sinusoid of
//! frequency ν cycles per pixel is about `(2πν h)²/24` relative with h = 1/32, below 3·10⁻³ of
//! the amplitude ½ up to the corners' ν = √2, two orders below the 4-spp errors measured.

use super::{markdown_table, sci, write_png_rgb8};
use crate::error::Result;
use crate::sampling::{dimensions as dim, Sampler, SamplerKind};
use rayon::prelude::*;
use std::path::Path;

/// Samples per pixel in the figure (the talk's comparison).
pub const SAMPLES_PER_PIXEL: u32 = 4;

/// Midpoint grid per pixel side for the reference.
pub const REFERENCE_GRID: u32 = 32;

/// The zone plate `½ + ½ sin(k r²)` at film point (x, y) of a `width`-pixel square film,
/// `k = 2π / width`, r measured from the film's centre.
pub fn zone_plate(x: f64, y: f64, width: u32) -> f64 {
    let c = width as f64 / 2.0;
    let r2 = (x - c).powi(2) + (y - c).powi(2);
    0.5 + 0.5 * (2.0 * std::f64::consts::PI / width as f64 * r2).sin()
}

/// The box-filtered zone plate of a `width × width` film by the `grid × grid` midpoint rule
/// per pixel, row-major.
pub fn zone_plate_reference(width: u32, grid: u32) -> Vec<f64> {
    let grid = grid.max(1);
    (0..width)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..width).map(move |x| {
                let mut sum = 0.0;
                for j in 0..grid {
                    for i in 0..grid {
                        let fx = x as f64 + (i as f64 + 0.5) / grid as f64;
                        let fy = y as f64 + (j as f64 + 0.5) / grid as f64;
                        sum += zone_plate(fx, fy, width);
                    }
                }
                sum / (grid * grid) as f64
            })
        })
        .collect()
}

/// The zone plate estimated with `spp` samples per pixel of `kind` (seed 0), row-major.
pub fn zone_plate_estimate(kind: SamplerKind, width: u32, spp: u32) -> Vec<f64> {
    let sampler = Sampler::new(kind, 0, (width, width)).with_samples_per_pixel(spp);
    (0..width)
        .into_par_iter()
        .flat_map_iter(|y| {
            let sampler = &sampler;
            (0..width).map(move |x| {
                let mut sum = 0.0;
                for i in 0..spp {
                    let mut stream = sampler.pixel_sample(x, y, i);
                    stream.seek(dim::FILM);
                    let u = stream.next_2d();
                    sum += zone_plate(x as f64 + u.x as f64, y as f64 + u.y as f64, width);
                }
                sum / spp.max(1) as f64
            })
        })
        .collect()
}

/// The study's result: the reference, every sampler's estimate and RMSE.
#[derive(Clone, Debug)]
pub struct ZonePlateStudy {
    /// Film width (and height).
    pub width: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// The reference image.
    pub reference: Vec<f64>,
    /// Per sampler kind ([`SamplerKind::ALL`] order): the image and its RMSE over pixels.
    pub estimates: Vec<(SamplerKind, Vec<f64>, f64)>,
}

/// Renders the zone plate with every sampler at `spp` and measures RMSE against the reference.
pub fn zone_plate_study(width: u32, spp: u32) -> ZonePlateStudy {
    let reference = zone_plate_reference(width, REFERENCE_GRID);
    let estimates = SamplerKind::ALL
        .iter()
        .map(|&kind| {
            let image = zone_plate_estimate(kind, width, spp);
            let rmse = super::rmse_between(&image, &reference);
            (kind, image, rmse)
        })
        .collect();
    ZonePlateStudy {
        width,
        spp,
        reference,
        estimates,
    }
}

impl ZonePlateStudy {
    /// The RMSE of `kind`.
    pub fn rmse(&self, kind: SamplerKind) -> Option<f64> {
        self.estimates.iter().find(|e| e.0 == kind).map(|e| e.2)
    }

    /// `zone-plate-reference.png` and `zone-plate-<sampler>.png` (grey, display values).
    ///
    /// # Errors
    /// A file cannot be written.
    pub fn write_pictures(&self, out: &Path) -> Result<()> {
        let grey = |values: &[f64]| -> Vec<u8> {
            values
                .iter()
                .flat_map(|v| [(v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8; 3])
                .collect()
        };
        let w = self.width;
        write_png_rgb8(
            &out.join("zone-plate-reference.png"),
            w,
            w,
            &grey(&self.reference),
        )?;
        for (kind, image, _) in &self.estimates {
            write_png_rgb8(
                &out.join(format!("zone-plate-{}.png", kind.name())),
                w,
                w,
                &grey(image),
            )?;
        }
        Ok(())
    }

    /// The RMSE table as markdown.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "## Zone plate at {} samples per pixel\n\n`½ + ½ sin(2π r²/W)` on a {w} × {w} film, \
             box-filtered; reference: {g} × {g} midpoint rule per pixel. Pictures: \
             `zone-plate-reference.png`, `zone-plate-<sampler>.png`.\n\n",
            self.spp,
            w = self.width,
            g = REFERENCE_GRID
        );
        let header = ["sampler".to_string(), "RMSE".to_string()];
        let rows: Vec<Vec<String>> = self
            .estimates
            .iter()
            .map(|(k, _, e)| vec![k.name().to_string(), sci(*e)])
            .collect();
        s.push_str(&markdown_table(&header, &rows));
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quasi_random_film_points_alias_less_than_random_at_four_spp() {
        // 64 × 64 film: 4096 pixel errors per sampler, so each RMSE is measured to about
        // 1/sqrt(2·4096) ≈ 1% relative. Measured: random 0.159, jittered 0.111, halton 0.112,
        // sobol 0.106, lattice 0.128 (its 4 first points (i/4, 3i/4 mod 1) lie on one line).
        // Asserted: every stratified kind below 0.8 × random (margins ≥ 25 sd), the lattice
        // below 0.9 × random (10 sd), and the (0, 2)-net at or below 2 × 2 jittering (4 sd).
        let study = zone_plate_study(64, SAMPLES_PER_PIXEL);
        let rmse = |k| study.rmse(k).unwrap();
        let random = rmse(SamplerKind::Random);
        for kind in [
            SamplerKind::Jittered,
            SamplerKind::Halton,
            SamplerKind::Sobol,
        ] {
            assert!(rmse(kind) < 0.8 * random, "{}", kind.name());
        }
        assert!(rmse(SamplerKind::Lattice) < 0.9 * random);
        assert!(rmse(SamplerKind::Sobol) < rmse(SamplerKind::Jittered));
    }

    #[test]
    fn reference_is_converged() {
        // Doubling the grid changes the reference by far less than the 4-spp errors (≥ 1e-2).
        let a = zone_plate_reference(32, REFERENCE_GRID);
        let b = zone_plate_reference(32, 2 * REFERENCE_GRID);
        assert!(super::super::rmse_between(&a, &b) < 1e-3);
    }
}
