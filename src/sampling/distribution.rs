//! Discrete distributions: lights chosen by power, triangles by area.

/// A discrete distribution over `0..n` proportional to non-negative weights, sampled by inverting
/// its cumulative sum.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    /// Cumulative sums normalised to end at 1; `cdf[0] = 0`, `cdf.len() = n + 1`.
    cdf: Vec<f64>,
    total: f64,
}

impl Distribution1D {
    /// Distribution proportional to `weights`. Returns `None` when no weight is positive and
    /// finite, so the caller can report *what* has nothing to sample.
    pub fn new(weights: &[f64]) -> Option<Self> {
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        cdf.push(0.0);
        let mut total = 0.0;
        for &w in weights {
            if w.is_finite() && w > 0.0 {
                total += w;
            }
            cdf.push(total);
        }
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        for c in &mut cdf {
            *c /= total;
        }
        Some(Distribution1D { cdf, total })
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    /// True when the distribution has no entries (never, for one built by [`Self::new`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sum of the weights it was built from.
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability of index `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        match (self.cdf.get(i), self.cdf.get(i + 1)) {
            (Some(a), Some(b)) => (b - a) as f32,
            _ => 0.0,
        }
    }

    /// Index `i` with probability `pmf(i)`, its probability, and `u` re-scaled to [0,1) within the
    /// chosen entry (so one uniform number can serve twice, as in pbrt).
    #[inline]
    pub fn sample(&self, u: f32) -> (usize, f32, f32) {
        let u = u as f64;
        // First entry whose upper cdf bound exceeds u; zero-weight entries are never chosen.
        let n = self.len();
        let i = self.cdf[1..].partition_point(|&c| c <= u).min(n - 1);
        let (lo, hi) = (self.cdf[i], self.cdf[i + 1]);
        let remapped = if hi > lo {
            ((u - lo) / (hi - lo)) as f32
        } else {
            0.0
        };
        (
            i,
            (hi - lo) as f32,
            remapped.clamp(0.0, 1.0 - f32::EPSILON / 2.0),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_follow_weights_and_skip_zeros() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]).unwrap();
        assert_eq!(d.sample(0.0).0, 0);
        assert_eq!(d.sample(0.2499).0, 0);
        assert_eq!(d.sample(0.25).0, 2);
        assert_eq!(d.sample(0.999_999_9).0, 2);
        assert!((d.pmf(2) - 0.75).abs() < 1e-7 && d.pmf(1) == 0.0 && d.pmf(7) == 0.0);
        let (_, p, r) = d.sample(0.625);
        assert!((p - 0.75).abs() < 1e-7 && (r - 0.5).abs() < 1e-6);
    }

    #[test]
    fn empty_or_invalid_weights_give_none() {
        assert!(Distribution1D::new(&[]).is_none());
        assert!(Distribution1D::new(&[0.0, -1.0, f64::NAN]).is_none());
    }
}
