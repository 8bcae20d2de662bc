//! The Cornell box at equal sample count for every sampler, against a long render.
//!
//! The embedded `cornell-box` at 64 × 64, full global illumination (path tracer, Russian
//! roulette), each sampler at 4, 16 and 64 spp with seed 0, RMSE over all pixels and over the
//! pixels that do not see the light directly. That mask ([`indirect_mask`]) removes the pixels
//! whose centre ray hits an emitter, grown by one pixel (the 3 × 3 neighbourhood), so that
//! pixels partly covering the light's edge go too: there the error is the film-position
//! integral of a high-contrast edge, not light transport.
//!
//! Reference: [`CornellOptions::reference_spp`] spp with `random` and another seed: independent
//! samples, whose own error (`sqrt(mean Var[mean])`) is reported beside the table, uncorrelated
//! with any of the renders compared.

use super::{equal_spp_table, render_path_traced, EqualSppTable};
use crate::camera::Camera;
use crate::error::Result;
use crate::film::Image;
use crate::sampling::SamplerKind;
use crate::scene::Scene;
use glam::Vec2;
use std::fmt::Write as _;
use std::path::Path;

/// Parameters of the study.
#[derive(Clone, Debug, PartialEq)]
pub struct CornellOptions {
    /// Film size.
    pub resolution: (u32, u32),
    /// Sample counts compared.
    pub spps: Vec<u32>,
    /// Samples per pixel of the reference.
    pub reference_spp: u32,
}

impl Default for CornellOptions {
    /// 64 × 64; 4, 16, 64 spp; reference 2048 spp.
    fn default() -> Self {
        CornellOptions {
            resolution: (64, 64),
            spps: vec![4, 16, 64],
            reference_spp: 2048,
        }
    }
}

/// Pixels that see no emitter through their centre nor have a neighbour (8-neighbourhood) that
/// does: `true` where the light is not seen directly. Row-major.
///
/// # Errors
/// An invalid camera for the resolution.
pub fn indirect_mask(scene: &Scene, resolution: (u32, u32)) -> Result<Vec<bool>> {
    let (w, h) = resolution;
    let camera = Camera::new(scene.camera(), w, h)?;
    let emitter: Vec<bool> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let ray = camera.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            scene
                .intersect(&ray)
                .is_some_and(|hit| scene.material(hit.material).is_emissive())
        })
        .collect();
    Ok(grow_mask(&emitter, w, h)
        .into_iter()
        .map(|near_light| !near_light)
        .collect())
}

/// `mask` dilated by one pixel (3 × 3 neighbourhood), row-major `w × h`.
pub fn grow_mask(mask: &[bool], w: u32, h: u32) -> Vec<bool> {
    let (w, h) = (w as i64, h as i64);
    let at = |x: i64, y: i64| {
        x >= 0 && y >= 0 && x < w && y < h && mask.get((y * w + x) as usize) == Some(&true)
    };
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| (-1..=1).any(|dy| (-1..=1).any(|dx| at(x + dx, y + dy))))
        .collect()
}

/// The measured Cornell box.
#[derive(Clone, Debug)]
pub struct CornellStudy {
    /// The options used.
    pub options: CornellOptions,
    /// The reference image.
    pub reference: Image,
    /// Pixels counted in the masked columns.
    pub masked_pixels: usize,
    /// RMSE per sampler and spp, all pixels and masked.
    pub table: EqualSppTable,
}

/// Seed of the reference, distinct from the compared renders' seed 0.
const REFERENCE_SEED: u64 = 0xc0e11;

/// Renders the reference and every sampler at every spp, and measures RMSE.
///
/// # Errors
/// A failed render (or no embedded Cornell box).
pub fn cornell_study(options: &CornellOptions) -> Result<CornellStudy> {
    let scene = Scene::embedded("cornell-box")?;
    let (reference, variance) = render_path_traced(
        &scene,
        SamplerKind::Random,
        REFERENCE_SEED,
        options.reference_spp,
        options.resolution,
        None,
    )?;
    let mask = indirect_mask(&scene, options.resolution)?;
    let table = equal_spp_table(&scene, &reference, &variance, &options.spps, None, &mask)?;
    Ok(CornellStudy {
        options: options.clone(),
        reference,
        masked_pixels: mask.iter().filter(|&&m| m).count(),
        table,
    })
}

impl CornellStudy {
    /// `cornell-reference.png` and `cornell-<sampler>-<spp>spp.png` (sRGB previews).
    ///
    /// # Errors
    /// A file cannot be written.
    pub fn write_pictures(&self, out: &Path) -> Result<()> {
        self.table.write_pictures(out, "cornell", &self.reference)
    }

    /// The table as markdown.
    pub fn markdown(&self) -> String {
        let (w, h) = self.options.resolution;
        let mut s = String::from("## Cornell box: RMSE at equal sample count\n\n");
        let _ = writeln!(
            s,
            "Embedded `cornell-box`, {w} × {h}, path tracer (NEE + MIS, Russian roulette), seed \
             0. Reference: {} spp `random`, another seed. \"indirect\": the {} of {} pixels \
             that do not see the light (emitter pixels grown by one pixel removed).\n",
            self.options.reference_spp,
            self.masked_pixels,
            w * h
        );
        s.push_str(&self.table.markdown(Some("indirect")));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grown_mask_covers_the_neighbourhood_and_stays_in_bounds() {
        let mut m = vec![false; 16];
        m[0] = true; // corner (0, 0) of a 4 × 4 image
        m[10] = true; // (2, 2)
        let g = grow_mask(&m, 4, 4);
        let expected: Vec<usize> = vec![0, 1, 4, 5, 6, 7, 9, 10, 11, 13, 14, 15];
        let got: Vec<usize> = (0..16).filter(|&i| g[i]).collect();
        assert_eq!(got, expected);
    }

    #[test]
    fn the_indirect_mask_removes_the_light_and_keeps_the_walls() {
        let scene = Scene::embedded("cornell-box").unwrap();
        let mask = indirect_mask(&scene, (32, 32)).unwrap();
        let removed = mask.iter().filter(|&&m| !m).count();
        // The light covers a few percent of the view; grown by a pixel it is still small.
        assert!(removed > 4 && removed < 32 * 32 / 8, "{removed} removed");
        // The centre of the image is the back wall, far from the light.
        assert!(mask[16 * 32 + 16]);
    }
}
