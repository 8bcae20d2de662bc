//! `jittered`: stratified (jittered) samples for the first dimensions, pseudo-random above.
//!
//! With n samples per pixel, each 2-D pair of the dimension table (film position, light position,
//! BSDF direction; see [`super::dimensions::pair_start`]) is split into an `n_x × n_y = n` grid,
//! `n_x` the largest divisor of n not above √n, and each 1-D decision into n intervals. Sample j
//! of a pixel takes stratum `π(j)` of a permutation π keyed by (pixel, round, pair), then a uniform
//! jitter inside it: `u = (cell + ξ) / count`, computed in 32-bit fixed point so u < 1 exactly.
//! Shuffling per pair decorrelates the pairs (the film stratum of a sample says nothing about its
//! light-position stratum), as pbrt's `StratifiedSampler` does with its per-dimension shuffles.
//!
//! Decisions:
//! - Sample indices beyond n start a new round of n strata with fresh permutations, so a
//!   progressive render (unknown n: [`DEFAULT_STRATA`] per round) stays stratified per round.
//! - Dimensions ≥ [`STRATIFIED_DIMENSIONS`] (the first four bounces) are hashed pseudo-random
//!   values: jittering is a per-pixel, per-dimension construction without high-dimensional
//!   structure, so deeper bounces gain nothing from it.
//! - Light paths have no pixel to stratify in: they are PCG32 streams like `random`.

use super::dimensions;
use super::hash::{hash_combine, hash_dimension, high32, permutation_element};
use super::u32_to_unit_f32;

/// Dimensions below this one are stratified; above, pseudo-random.
pub const STRATIFIED_DIMENSIONS: u32 = dimensions::bounce(4);

/// Strata per round when the sample count is unknown (a 4 × 4 grid).
pub const DEFAULT_STRATA: u32 = 16;

/// The grid of n strata: `(n, n_x)` with `n_x` the largest divisor of n with `n_x² ≤ n`.
pub(crate) fn strata_grid(samples_per_pixel: Option<u32>) -> (u32, u32) {
    let n = samples_per_pixel.unwrap_or(DEFAULT_STRATA).max(1);
    let mut columns = (n as f64).sqrt() as u32;
    while columns > 1 && n % columns != 0 {
        columns -= 1;
    }
    (n, columns.max(1))
}

/// `(cell + ξ) / count` with ξ = jitter / 2^32, floored to 32-bit fixed point (< 1 since cell < count).
#[inline]
fn jittered_in_stratum(cell: u32, count: u32, jitter: u32) -> f32 {
    u32_to_unit_f32(((((cell as u64) << 32) | jitter as u64) / count.max(1) as u64) as u32)
}

/// The stream of one pixel sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct JitteredStream {
    pixel_key: u64,
    sample_key: u64,
    index: u32,
    strata: u32,
    columns: u32,
}

impl JitteredStream {
    pub(crate) fn new(pixel_key: u64, index: u32, (strata, columns): (u32, u32)) -> Self {
        JitteredStream {
            pixel_key,
            sample_key: hash_combine(pixel_key, index as u64),
            index,
            strata,
            columns,
        }
    }

    #[inline]
    pub(crate) fn sample(&self, dimension: u32) -> f32 {
        let jitter = high32(hash_dimension(self.sample_key, dimension));
        if dimension >= STRATIFIED_DIMENSIONS {
            return u32_to_unit_f32(jitter);
        }
        let round = hash_combine(self.pixel_key, (self.index / self.strata) as u64);
        let j = self.index % self.strata;
        match dimensions::pair_start(dimension) {
            Some(first) => {
                let stratum =
                    permutation_element(j, self.strata, hash_combine(round, first as u64));
                if dimension == first {
                    jittered_in_stratum(stratum % self.columns, self.columns, jitter)
                } else {
                    jittered_in_stratum(stratum / self.columns, self.strata / self.columns, jitter)
                }
            }
            None => {
                let stratum =
                    permutation_element(j, self.strata, hash_combine(round, dimension as u64));
                jittered_in_stratum(stratum, self.strata, jitter)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_the_most_square_factorisation() {
        assert_eq!(strata_grid(Some(16)), (16, 4));
        assert_eq!(strata_grid(Some(8)), (8, 2));
        assert_eq!(strata_grid(Some(7)), (7, 1));
        assert_eq!(strata_grid(Some(0)), (1, 1));
        assert_eq!(strata_grid(None), (DEFAULT_STRATA, 4));
    }

    #[test]
    fn jitter_in_the_last_stratum_stays_below_one() {
        assert!(jittered_in_stratum(2, 3, u32::MAX) < 1.0);
        assert!(jittered_in_stratum(0, 1, u32::MAX) < 1.0);
    }
}
