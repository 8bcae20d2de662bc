//! `random`: independent pseudo-random numbers from PCG32 (O'Neill, "PCG: A Family of Simple Fast
//! Space-Efficient Statistically Good Algorithms for Random Number Generation", 2014).
//!
//! PCG-XSH-RR 64/32: a 64-bit LCG `s ← s·6364136223846793005 + c` (c odd selects the stream)
//! whose output is `rotr32(((s ⊕ (s >> 18)) >> 27), s >> 59)` of the old state.
//!
//! Each (pixel, sample) and each light path gets its own stream: state and increment are hashed
//! from (seed, pixel, sample) or (seed, path index). Dimension d is output number d of the stream;
//! random access (a `seek` backwards or forwards) jumps the LCG in O(log distance) steps (Brown,
//! "Random Number Generation with Arbitrary Strides", 1994), so sequential reads cost one step each.

use super::hash::{hash_combine, mix64};
use super::u32_to_unit_f32;

const MULTIPLIER: u64 = 6_364_136_223_846_793_005;

/// A PCG32 generator: 64-bit state, odd 64-bit increment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pcg32 {
    state: u64,
    increment: u64,
}

impl Pcg32 {
    /// The generator with initial state `init_state` on stream `stream` (PCG's reference seeding:
    /// step, add the state, step).
    pub fn new(init_state: u64, stream: u64) -> Self {
        let mut rng = Pcg32 {
            state: 0,
            increment: (stream << 1) | 1,
        };
        rng.step();
        rng.state = rng.state.wrapping_add(init_state);
        rng.step();
        rng
    }

    #[inline]
    fn step(&mut self) {
        self.state = self
            .state
            .wrapping_mul(MULTIPLIER)
            .wrapping_add(self.increment);
    }

    /// Next 32 output bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.step();
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        xorshifted.rotate_right((old >> 59) as u32)
    }

    /// Next value in [0, 1) (never 1.0).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        u32_to_unit_f32(self.next_u32())
    }

    /// Skip `delta` outputs (mod 2^64, so a "negative" delta goes back): the LCG composed with
    /// itself delta times is `s ↦ A·s + C` with (A, C) accumulated by repeated squaring.
    pub fn advance(&mut self, mut delta: u64) {
        let (mut acc_mult, mut acc_plus) = (1u64, 0u64);
        let (mut cur_mult, mut cur_plus) = (MULTIPLIER, self.increment);
        while delta > 0 {
            if delta & 1 == 1 {
                acc_mult = acc_mult.wrapping_mul(cur_mult);
                acc_plus = acc_plus.wrapping_mul(cur_mult).wrapping_add(cur_plus);
            }
            cur_plus = cur_mult.wrapping_add(1).wrapping_mul(cur_plus);
            cur_mult = cur_mult.wrapping_mul(cur_mult);
            delta >>= 1;
        }
        self.state = acc_mult.wrapping_mul(self.state).wrapping_add(acc_plus);
    }
}

/// The stream of one pixel sample or light path: dimension d is the d-th PCG32 output.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RandomStream {
    rng: Pcg32,
    /// The dimension the generator's next output belongs to.
    at: u32,
}

impl RandomStream {
    /// Stream for the hashed key of a (pixel, sample) or light path.
    pub(crate) fn new(key: u64) -> Self {
        RandomStream {
            rng: Pcg32::new(mix64(key), hash_combine(key, 0x7063_6733_3273_7472)),
            at: 0,
        }
    }

    #[inline]
    pub(crate) fn sample(&mut self, dimension: u32) -> f32 {
        if dimension != self.at {
            self.rng.advance((dimension as i64 - self.at as i64) as u64);
        }
        self.at = dimension.wrapping_add(1);
        self.rng.next_f32()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_pcg32_output() {
        // pcg32 demo of the reference implementation: initstate 42, initseq 54.
        let mut rng = Pcg32::new(42, 54);
        let expected = [
            0xa15c02b7u32,
            0x7b47f409,
            0xba1d3330,
            0x83d2f293,
            0xbfa4784b,
            0xcbed606e,
        ];
        for e in expected {
            assert_eq!(rng.next_u32(), e);
        }
    }

    #[test]
    fn advance_matches_stepping_forwards_and_backwards() {
        let mut a = Pcg32::new(42, 54);
        let mut b = a;
        for _ in 0..1000 {
            a.next_u32();
        }
        b.advance(1000);
        assert_eq!(a, b);
        b.advance(1000u64.wrapping_neg());
        assert_eq!(b, Pcg32::new(42, 54));
    }

    #[test]
    fn seeking_gives_the_same_values_as_reading_in_order() {
        let mut seq = RandomStream::new(99);
        let in_order: Vec<f32> = (0..40).map(|d| seq.sample(d)).collect();
        let mut rnd = RandomStream::new(99);
        for d in [17u32, 3, 39, 0, 18, 4, 5] {
            assert_eq!(rnd.sample(d).to_bits(), in_order[d as usize].to_bits());
        }
    }
}
