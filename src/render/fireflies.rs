//! Firefly count: pixels of one pass far brighter than that pass's typical pixel.
//!
//! A pixel's pass value v is a **firefly** when its luminance Y(v) = 0.2126 r + 0.7152 g +
//! 0.0722 b lies at least [`FIREFLY_STOPS`] stops (2^10 = 1024×) above the median luminance of
//! the pass's non-zero pixels, both measured in quarter stops:
//!
//!   firefly ⇔ ⌊4 log₂ Y(v)⌋ ≥ ⌊4 log₂ Y_median⌋ + 4 · FIREFLY_STOPS.
//!
//! Decisions, and why:
//! - **The median, not the mean**: one firefly of value V among N pixels lifts the mean by V/N,
//!   so a mean-based threshold hides the very outliers it should find; the median moves by at
//!   most one rank. A median + k·MAD rule was not taken: on images that are exactly uniform
//!   (an albedo-0 furnace) the MAD is 0 and every rounding difference would count.
//! - **Non-zero pixels only**: scenes with a black background (sky, escaped rays) would have a
//!   median of 0 and make every lit pixel a firefly.
//! - **10 stops**: the legitimate range within one pass (an emitter seen directly next to a dim
//!   wall, about 6–7 stops in the Cornell box) stays below it; the G → ∞ splotches of unbounded
//!   VPLs lie far above it. A visible emitter much smaller than a pixel (a point of radiance 1e8)
//!   is counted: it is an outlier of the pass, which is what the count reports.
//! - **A histogram of quarter stops**, counted per row and added to shared atomic counters: the
//!   threshold needs the median of the whole pass, and a histogram gives the median and the
//!   count above any bin in one read, with memory independent of the film size (and counts are
//!   sums, so the result does not depend on thread scheduling). The price is that the median is
//!   known to a quarter stop (19 %), which is why the rule above is stated in bins.
//! - NaN, infinite and negative values are not counted here: they are `invalid_samples`.

use glam::Vec3;
use std::sync::atomic::{AtomicU32, Ordering};

/// Stops above the pass's median non-zero luminance from which a pixel is a firefly.
pub const FIREFLY_STOPS: i32 = 10;
/// Histogram bins per stop.
const BINS_PER_STOP: i32 = 4;
/// Bin of luminance 1: positive finite f32 luminances (2^-149 … 2^128) land in bins 4 … 1112.
const OFFSET: i32 = 150 * BINS_PER_STOP;
/// Bins in a histogram.
const BINS: usize = (OFFSET + 130 * BINS_PER_STOP) as usize;

/// Rec. 709 luminance Y = 0.2126 r + 0.7152 g + 0.0722 b ([`crate::material::luminance`]).
#[inline]
pub fn luminance(v: Vec3) -> f32 {
    crate::material::luminance(v)
}

/// Smallest 23-bit mantissa fraction t with 1 + t/2²³ ≥ 2^(j/4), for j = 1, 2, 3: the quarter-stop
/// boundaries inside one octave (each 2^(j/4) is irrational, so no f32 equals one).
const QUARTER_STOP_MANTISSAS: [u32; 3] = [1_587_185, 3_474_676, 5_719_293];

/// ⌊4 log₂ y⌋ + [`OFFSET`] for a positive finite `y`, from its bits: exact (log2f and a multiply
/// round near the boundaries), and without the libm calls `log2f` (0.6 % of perf's samples of
/// the path tracer, one per pixel and pass) and `floor`.
#[inline]
fn bin(y: f32) -> usize {
    // Subnormals: scale by 2⁶⁴ (exact) and take 64 stops off.
    let (bits, scaled_stops) = if y < f32::MIN_POSITIVE {
        ((y * 18_446_744_073_709_551_616.0).to_bits(), 64)
    } else {
        (y.to_bits(), 0)
    };
    let exponent = (bits >> 23) as i32 - 127 - scaled_stops;
    let mantissa = bits & 0x7f_ffff;
    let quarter = QUARTER_STOP_MANTISSAS
        .iter()
        .filter(|&&t| mantissa >= t)
        .count() as i32;
    (BINS_PER_STOP * exponent + quarter + OFFSET).clamp(0, BINS as i32 - 1) as usize
}

/// Quarter-stop histogram of one pass's positive, finite pixel luminances, shared by the row
/// tasks. A row counts into its own [`RowHistogram`] and adds it here once: one atomic add per
/// pixel made the two threads' cores pass the bins' cache lines back and forth (the atomic was
/// 0.7 % of the path tracer's time).
pub(crate) struct PassHistogram {
    bins: Vec<AtomicU32>,
}

/// One row's counts for one pass at a time, added to a [`PassHistogram`] by
/// [`RowHistogram::flush_into`].
pub(crate) struct RowHistogram {
    bins: Vec<u32>,
    /// The bins touched since the last flush, `lowest ..= highest` (empty when lowest > highest).
    lowest: usize,
    highest: usize,
}

impl RowHistogram {
    /// An empty row histogram.
    pub fn new() -> Self {
        RowHistogram {
            bins: vec![0; BINS],
            lowest: BINS,
            highest: 0,
        }
    }

    /// Adds one pixel's pass value (zero, negative and non-finite luminances are not counted).
    #[inline]
    pub fn record(&mut self, value: Vec3) {
        let y = luminance(value);
        if y > 0.0 && y.is_finite() {
            let b = bin(y);
            self.bins[b] += 1;
            self.lowest = self.lowest.min(b);
            self.highest = self.highest.max(b);
        }
    }

    /// Adds the counts to `pass` and empties this histogram.
    pub fn flush_into(&mut self, pass: &PassHistogram) {
        if self.lowest > self.highest {
            return;
        }
        let range = self.lowest..=self.highest;
        for (count, total) in self.bins[range.clone()].iter_mut().zip(&pass.bins[range]) {
            if *count > 0 {
                total.fetch_add(*count, Ordering::Relaxed);
                *count = 0;
            }
        }
        self.lowest = BINS;
        self.highest = 0;
    }
}

impl PassHistogram {
    /// An empty histogram.
    pub fn new() -> Self {
        PassHistogram {
            bins: (0..BINS).map(|_| AtomicU32::new(0)).collect(),
        }
    }

    /// Pixels at least [`FIREFLY_STOPS`] above the median bin of the non-zero pixels.
    pub fn fireflies(&self) -> u64 {
        let counts: Vec<u64> = self
            .bins
            .iter()
            .map(|b| b.load(Ordering::Relaxed) as u64)
            .collect();
        let n: u64 = counts.iter().sum();
        if n == 0 {
            return 0;
        }
        // The median's bin: the first whose cumulative count reaches half the pixels.
        let mut cumulative = 0;
        let median = counts
            .iter()
            .position(|&c| {
                cumulative += c;
                2 * cumulative >= n
            })
            .unwrap_or(0);
        let threshold = median + (FIREFLY_STOPS * BINS_PER_STOP) as usize;
        counts.get(threshold..).map_or(0, |c| c.iter().sum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(values: &[f32]) -> u64 {
        let h = PassHistogram::new();
        let mut row = RowHistogram::new();
        for &v in values {
            row.record(Vec3::splat(v));
        }
        row.flush_into(&h);
        row.flush_into(&h); // a second flush of an empty row adds nothing
        h.fireflies()
    }

    #[test]
    fn uniform_and_moderately_varied_passes_have_no_fireflies() {
        assert_eq!(count(&[0.5; 100]), 0);
        // 9 stops of range: still below the threshold.
        let values: Vec<f32> = (0..100).map(|i| 2f32.powi(i % 10)).collect();
        assert_eq!(count(&values), 0);
    }

    #[test]
    fn pixels_over_a_thousand_times_the_median_are_fireflies() {
        let mut values = vec![1.0f32; 1000];
        values[3] = 1100.0;
        values[7] = 1e30;
        values[9] = 500.0; // 9 stops: not one
        assert_eq!(count(&values), 2);
    }

    #[test]
    fn black_background_does_not_lower_the_threshold() {
        // Zeros are not part of the median: 900 black pixels, 100 lit at 1 and one at 5000.
        let mut values = vec![0.0f32; 900];
        values.extend(std::iter::repeat_n(1.0, 100));
        values.push(5000.0);
        assert_eq!(count(&values), 1);
    }

    #[test]
    fn invalid_values_are_not_counted_as_fireflies() {
        let mut values = vec![1.0f32; 10];
        values.extend([f32::NAN, f32::INFINITY, -1e30]);
        assert_eq!(count(&values), 0);
        // Extremes of the f32 range land in the histogram without overflow.
        assert_eq!(count(&[1e-40, 1e38]), 1);
    }

    #[test]
    fn bins_are_exact_quarter_stops() {
        // The boundaries' mantissas: the first f32 at or above 2^(j/4) in [1, 2).
        for (j, &t) in QUARTER_STOP_MANTISSAS.iter().enumerate() {
            let boundary = 2f64.powf((j + 1) as f64 / 4.0);
            let at = f32::from_bits(127 << 23 | t) as f64;
            let below = f32::from_bits(127 << 23 | (t - 1)) as f64;
            assert!(below < boundary && boundary <= at, "boundary {j}");
        }
        // Against floor(4 log2 y) in f64 (which has the headroom to be right away from the
        // boundaries), over normal and subnormal values.
        let mut y = f32::from_bits(1);
        while y.is_finite() {
            let expected = (4.0 * (y as f64).log2()).floor() as i32 + OFFSET;
            assert_eq!(bin(y) as i32, expected, "y = {y:e}");
            y *= 1.37;
            y = f32::from_bits(y.to_bits() + 1);
        }
        assert_eq!(bin(1.0) as i32, OFFSET);
        assert_eq!(bin(f32::MAX) as i32, OFFSET + 4 * 127 + 3);
        assert!(bin(f32::MAX) < BINS);
        assert_eq!(bin(f32::from_bits(1)) as i32, OFFSET - 4 * 149);
    }
}
