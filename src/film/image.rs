//! A linear RGB float image, with the statistics the tests and reports need.

use glam::{DVec3, Vec3};

/// Linear RGB pixels, row-major, (0, 0) = top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    width: u32,
    height: u32,
    pixels: Vec<Vec3>,
}

impl Image {
    /// An image from a function of the pixel index `y·width + x`.
    pub fn from_fn(width: u32, height: u32, f: impl Fn(usize) -> Vec3) -> Self {
        let pixels = (0..width as usize * height as usize).map(f).collect();
        Image {
            width,
            height,
            pixels,
        }
    }

    /// An image from its pixels; `None` when the count does not match the size.
    pub fn from_pixels(width: u32, height: u32, pixels: Vec<Vec3>) -> Option<Self> {
        (pixels.len() == width as usize * height as usize).then_some(Image {
            width,
            height,
            pixels,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// All pixels, row-major.
    pub fn pixels(&self) -> &[Vec3] {
        &self.pixels
    }

    /// Pixel (x, y).
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }

    /// Per-channel mean over all pixels (f64 accumulation).
    pub fn mean(&self) -> DVec3 {
        let n = self.pixels.len().max(1) as f64;
        self.pixels.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n
    }

    /// Number of channel values that are NaN, infinite or negative: none may ever occur.
    pub fn invalid_values(&self) -> usize {
        self.pixels
            .iter()
            .flat_map(|p| p.to_array())
            .filter(|v| !v.is_finite() || *v < 0.0)
            .count()
    }

    /// RMS error over all channel values against `reference` (the metric `oiiotool --diff`
    /// prints); `None` when the sizes differ.
    pub fn rmse(&self, reference: &Image) -> Option<f64> {
        if (self.width, self.height) != (reference.width, reference.height) {
            return None;
        }
        let n = (self.pixels.len() * 3).max(1) as f64;
        let se: f64 = self
            .pixels
            .iter()
            .zip(&reference.pixels)
            .map(|(a, b)| {
                let d = (*a - *b).as_dvec3();
                d.dot(d)
            })
            .sum();
        Some((se / n).sqrt())
    }
}

impl Image {
    /// Sets pixel `index` (row-major).
    pub(crate) fn set(&mut self, index: usize, value: Vec3) {
        if let Some(p) = self.pixels.get_mut(index) {
            *p = value;
        }
    }
}
