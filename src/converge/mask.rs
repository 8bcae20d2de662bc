//! The pixels that see an emitter directly, found geometrically.
//!
//! A pixel is an emitter pixel when the camera ray through any of a 3 × 3 grid of points in it
//! (at 1/6, 1/2, 5/6 of the pixel in x and y, the centre included) first hits a surface whose
//! material emits; the set is then grown by one pixel (8-neighbourhood), because the box filter
//! blends the light's edge into the pixels beside it.
//!
//! Why geometry and not a threshold on the reference: a threshold depends on the exposure and
//! misses the light's partially covered border pixels, which carry most of the edge's error;
//! the first hit is exact. The 3 × 3 grid catches a light covering a ninth of a pixel or more;
//! thinner slivers fall into the one-pixel growth of their neighbour.
//!
//! Left out deliberately: emitters seen through mirrors or glass (a specular bounce before the
//! emitter) are not marked: their error is light transport, which is what the metric is for.

use crate::camera::Camera;
use crate::error::Result;
use crate::scene::Scene;
use glam::Vec2;

/// Sub-pixel offsets probed per axis.
const PROBES: [f32; 3] = [1.0 / 6.0, 0.5, 5.0 / 6.0];

/// Which pixels see an emitter directly (grown by one pixel), row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EmitterMask {
    width: u32,
    height: u32,
    emitter: Vec<bool>,
}

impl EmitterMask {
    /// The mask of `scene` seen by its camera on a `resolution` film, grown by one pixel.
    ///
    /// # Errors
    /// The camera is invalid for that film size.
    pub fn from_camera(scene: &Scene, resolution: (u32, u32)) -> Result<Self> {
        let (width, height) = resolution;
        crate::scene::load::validate_resolution(width, height)?;
        let camera = Camera::new(scene.camera(), width, height)?;
        let direct = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| {
                PROBES.iter().any(|&dy| {
                    PROBES.iter().any(|&dx| {
                        let ray = camera.generate_ray(Vec2::new(x as f32 + dx, y as f32 + dy));
                        scene
                            .intersect(&ray)
                            .is_some_and(|hit| scene.material(hit.material).is_emissive())
                    })
                })
            })
            .collect();
        Ok(Self::grown(width, height, direct))
    }

    /// A mask from per-pixel "sees an emitter" flags (row-major), grown by one pixel when `grow`;
    /// `None` when the count does not match the size.
    pub fn from_direct_hits(
        width: u32,
        height: u32,
        direct: Vec<bool>,
        grow: bool,
    ) -> Option<Self> {
        if direct.len() != width as usize * height as usize {
            return None;
        }
        Some(if grow {
            Self::grown(width, height, direct)
        } else {
            EmitterMask {
                width,
                height,
                emitter: direct,
            }
        })
    }

    /// Dilation by the 3 × 3 square: a pixel is in when any neighbour (or itself) is.
    fn grown(width: u32, height: u32, direct: Vec<bool>) -> Self {
        let (w, h) = (width as i64, height as i64);
        let at =
            |x: i64, y: i64| x >= 0 && y >= 0 && x < w && y < h && direct[(y * w + x) as usize];
        let emitter = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| (-1..=1).any(|dy| (-1..=1).any(|dx| at(x + dx, y + dy))))
            .collect();
        EmitterMask {
            width,
            height,
            emitter,
        }
    }

    /// Film size.
    pub fn resolution(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// True when pixel `index` (row-major) is an emitter pixel; false outside the film.
    pub fn is_emitter(&self, index: usize) -> bool {
        self.emitter.get(index).copied().unwrap_or(false)
    }

    /// Number of emitter pixels.
    pub fn count(&self) -> usize {
        self.emitter.iter().filter(|&&e| e).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growing_adds_the_eight_neighbours_clipped_at_the_border() {
        let mut direct = vec![false; 5 * 4];
        direct[5 + 2] = true; // (2, 1)
        direct[3 * 5 + 4] = true; // (4, 3), a corner
        let m = EmitterMask::from_direct_hits(5, 4, direct, true).unwrap();
        for y in 0..4 {
            for x in 0..5 {
                let near_a = (x as i32 - 2).abs() <= 1 && (y as i32 - 1).abs() <= 1;
                let near_b = x >= 3 && y >= 2;
                assert_eq!(m.is_emitter(y * 5 + x), near_a || near_b, "({x}, {y})");
            }
        }
        // 9 + 4 pixels, (3, 2) in both blocks.
        assert_eq!(m.count(), 9 + 4 - 1);
        assert!(!m.is_emitter(1000));
        assert!(EmitterMask::from_direct_hits(5, 4, vec![false; 3], true).is_none());
    }

    #[test]
    fn cornell_box_mask_is_the_light_quad_and_its_border() {
        let scene = Scene::embedded("cornell-box").unwrap();
        let (w, h) = (64u32, 64u32);
        let mask = EmitterMask::from_camera(&scene, (w, h)).unwrap();
        // The light spans x 213..343 of the 556 mm wide box, seen from the front: a small
        // rectangle at the top centre. Its pixel count, grown by one, is a few percent.
        let n = mask.count();
        assert!(n > 20 && n < (w * h / 20) as usize, "{n} emitter pixels");
        // The centre column near the top is in, the corners and the image centre are out.
        let in_column = (0..h / 4).any(|y| mask.is_emitter((y * w + w / 2) as usize));
        assert!(in_column);
        for (x, y) in [
            (0, 0),
            (w - 1, 0),
            (0, h - 1),
            (w - 1, h - 1),
            (w / 2, h / 2),
        ] {
            assert!(!mask.is_emitter((y * w + x) as usize), "({x}, {y})");
        }
        // Left-right symmetric up to a pixel: the light is centred in x (278 = box centre).
        let cols: Vec<u32> = (0..w)
            .filter(|&x| (0..h).any(|y| mask.is_emitter((y * w + x) as usize)))
            .collect();
        let (lo, hi) = (cols[0], cols[cols.len() - 1]);
        assert!(
            ((lo as i32) - (w - 1 - hi) as i32).abs() <= 1,
            "columns {lo}..{hi}"
        );
    }
}
