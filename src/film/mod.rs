//! The accumulation buffer: per-pixel sums over passes, and the images made from them.
//!
//! A render is a sequence of passes; pass `k` is defined by its index alone (its camera samples and,
//! for instant radiosity, its VPL set come from index `k` of the sampler's sequences). The film keeps,
//! per pixel, the plain sum of the pass values and the sum of their squares, with the number of
//! passes as the weight:
//!
//!   Ī = (1/K) Σ_k I_k,   Var\[Ī\] ≈ (Σ I_k² / K − Ī²) / (K − 1).
//!
//! Sums are f64 so that merging films of disjoint pass ranges (checkpoints, cluster splits) loses
//! nothing measurable, and each pixel's sum is added in pass order by exactly one thread, so a
//! render is bitwise identical for any thread count.

mod checkpoint;
mod exr;
mod image;
mod png;

pub use self::checkpoint::{
    fingerprint as checkpoint_fingerprint, Checkpoint, CHECKPOINT_MAGIC, CHECKPOINT_VERSION,
};
pub(crate) use self::exr::write_atomically;
pub use self::exr::{read_exr, write_exr, ImageMetadata};
pub use self::image::Image;
pub use self::png::write_png_preview;

use crate::error::{Error, Result};
use glam::{DVec3, Vec3};

/// Per-pixel running sums over passes.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    width: u32,
    height: u32,
    sum: Vec<DVec3>,
    sum_sq: Vec<DVec3>,
    passes: u64,
    /// Σ_k m_k and Σ_k m_k² of the pass images' means m_k: the error bar of the image mean,
    /// which per-pixel variances cannot give when a pass's pixels are correlated (a VPL set
    /// lights every pixel of its pass).
    image_mean_sum: DVec3,
    image_mean_sum_sq: DVec3,
}

/// The accumulators of one film row, handed to one rendering task.
pub struct FilmRow<'a> {
    /// Row index (0 = top).
    pub y: u32,
    sum: &'a mut [DVec3],
    sum_sq: &'a mut [DVec3],
}

impl FilmRow<'_> {
    /// Adds the value of one pass at column `x`.
    #[inline]
    pub fn add(&mut self, x: u32, value: Vec3) {
        let v = value.as_dvec3();
        self.sum[x as usize] += v;
        self.sum_sq[x as usize] += v * v;
    }

    /// Number of pixels in the row.
    pub fn width(&self) -> u32 {
        self.sum.len() as u32
    }
}

impl Film {
    /// An empty film of `width × height` pixels.
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            sum: vec![DVec3::ZERO; n],
            sum_sq: vec![DVec3::ZERO; n],
            passes: 0,
            image_mean_sum: DVec3::ZERO,
            image_mean_sum_sq: DVec3::ZERO,
        }
    }

    /// Film width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Film height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of passes accumulated (the weight of the sums).
    pub fn passes(&self) -> u64 {
        self.passes
    }

    /// Rows for filling in parallel; the caller adds `count` passes to every pixel and then calls
    /// [`Film::finish_passes`] with the same count.
    pub fn rows_mut(&mut self) -> impl rayon::iter::IndexedParallelIterator<Item = FilmRow<'_>> {
        use rayon::prelude::*;
        let w = self.width.max(1) as usize;
        self.sum
            .par_chunks_mut(w)
            .zip(self.sum_sq.par_chunks_mut(w))
            .enumerate()
            .map(|(y, (sum, sum_sq))| FilmRow {
                y: y as u32,
                sum,
                sum_sq,
            })
    }

    /// Records that `count` more passes were added to every pixel.
    pub fn finish_passes(&mut self, count: u64) {
        self.passes += count;
    }

    /// Records the image mean (over all pixels) of one finished pass, for
    /// [`Film::variance_of_image_mean`]. The render loop calls it once per pass, in pass order.
    pub fn record_pass_mean(&mut self, mean: DVec3) {
        self.image_mean_sum += mean;
        self.image_mean_sum_sq += mean * mean;
    }

    /// Adds another film's sums (disjoint pass ranges of the same render).
    ///
    /// # Errors
    /// The films differ in size.
    pub fn merge(&mut self, other: &Film) -> Result<()> {
        if (self.width, self.height) != (other.width, other.height) {
            return Err(Error::Settings(format!(
                "cannot merge a {}x{} film into a {}x{} film",
                other.width, other.height, self.width, self.height
            )));
        }
        for (a, b) in self.sum.iter_mut().zip(&other.sum) {
            *a += *b;
        }
        for (a, b) in self.sum_sq.iter_mut().zip(&other.sum_sq) {
            *a += *b;
        }
        self.passes += other.passes;
        self.image_mean_sum += other.image_mean_sum;
        self.image_mean_sum_sq += other.image_mean_sum_sq;
        Ok(())
    }

    /// The estimate Ī = sum / passes (black before the first pass).
    pub fn mean(&self) -> Image {
        let k = self.passes.max(1) as f64;
        Image::from_fn(self.width, self.height, |i| (self.sum[i] / k).as_vec3())
    }

    /// Per-pixel variance of the mean, (Σ I_k²/K − Ī²)/(K − 1); zero with fewer than two passes.
    pub fn variance_of_mean(&self) -> Image {
        let k = self.passes as f64;
        Image::from_fn(self.width, self.height, |i| {
            if self.passes < 2 {
                return Vec3::ZERO;
            }
            let mean = self.sum[i] / k;
            ((self.sum_sq[i] / k - mean * mean).max(DVec3::ZERO) / (k - 1.0)).as_vec3()
        })
    }

    /// Variance of the image mean, per channel, from the spread of the pass images' means:
    /// (Σ m_k²/K − m̄²)/(K − 1). Passes are independent estimates for the pseudo-random sampler
    /// (conservative for quasi-Monte Carlo ones, whose passes are negatively correlated); zero with
    /// fewer than two recorded passes.
    pub fn variance_of_image_mean(&self) -> DVec3 {
        if self.passes < 2 {
            return DVec3::ZERO;
        }
        let k = self.passes as f64;
        let m = self.image_mean_sum / k;
        ((self.image_mean_sum_sq / k - m * m).max(DVec3::ZERO)) / (k - 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    fn fill(film: &mut Film, passes: std::ops::Range<u64>) {
        film.rows_mut().for_each(|mut row| {
            for k in passes.clone() {
                for x in 0..row.width() {
                    let v = ((x + 3 * row.y) as f32 * 0.1 + k as f32).sin().abs();
                    row.add(x, Vec3::new(v, 2.0 * v, 0.5));
                }
            }
        });
        film.finish_passes(passes.end - passes.start);
        for _ in passes {
            film.record_pass_mean(DVec3::ZERO);
        }
    }

    #[test]
    fn merging_disjoint_pass_ranges_equals_one_run() {
        let mut whole = Film::new(7, 5);
        fill(&mut whole, 0..6);
        let mut a = Film::new(7, 5);
        fill(&mut a, 0..4);
        let mut b = Film::new(7, 5);
        fill(&mut b, 4..6);
        a.merge(&b).unwrap();
        assert_eq!(a.passes(), 6);
        for (x, y) in a.mean().pixels().iter().zip(whole.mean().pixels()) {
            assert!((*x - *y).abs().max_element() < 1e-6);
        }
        assert!(a.merge(&Film::new(3, 3)).is_err());
    }

    #[test]
    fn variance_of_mean_matches_definition() {
        let mut f = Film::new(1, 1);
        for v in [1.0f32, 2.0, 4.0] {
            f.rows_mut().for_each(|mut r| r.add(0, Vec3::splat(v)));
            f.finish_passes(1);
        }
        // Sample variance of {1,2,4} is 7/3; of the mean, 7/9.
        let var = f.variance_of_mean().pixels()[0].x;
        assert!((var - 7.0 / 9.0).abs() < 1e-6);
        assert!((f.mean().pixels()[0].x - 7.0 / 3.0).abs() < 1e-6);
    }
}
