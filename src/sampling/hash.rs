//! Integer hashes and keyed permutations shared by the generators.
//!
//! Everything a generator randomises (scramble seeds, strata shuffles, Cranley–Patterson shifts,
//! PRNG streams) is derived from a 64-bit key by these functions, so a value is a pure function of
//! (pixel or path index, sample index, dimension, seed).
//!
//! - [`mix64`]: SplitMix64's finaliser, a bijective avalanche mix (Steele, Lea, Flood 2014).
//! - [`laine_karras_permutation`]: Vegdahl's improved Laine–Karras hash ("Building a Better LK
//!   Hash", 2021). Each output bit depends only on the same and lower input bits, which is what
//!   makes [`nested_uniform_scramble`] a nested uniform (Owen) scramble after bit reversal
//!   (Burley, "Practical Hash-based Owen Scrambling", JCGT 2020).
//! - [`permutation_element`]: the i-th element of a keyed pseudo-random permutation of [0, n),
//!   in O(1) expected time and no memory: a keyed bijection of [0, 2^k) (xor, odd multiply,
//!   xorshift rounds, each invertible on k bits) restricted to [0, n) by cycle walking (Black &
//!   Rogaway 2002). Used to shuffle strata without storing them.

/// SplitMix64 finaliser: a bijective 64-bit mix.
pub(crate) const fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(MIX64_MULTIPLIERS[0]);
    z = (z ^ (z >> 27)).wrapping_mul(MIX64_MULTIPLIERS[1]);
    z ^ (z >> 31)
}

/// The two odd multipliers of [`mix64`] (also read by the AVX2 block form, `sobol::avx2`).
pub(crate) const MIX64_MULTIPLIERS: [u64; 2] = [0xbf58_476d_1ce4_e5b9, 0x94d0_49bb_1331_11eb];

/// Hash of a key and one more word: `mix64(key ⊕ mix64(word + φ·2^64))`. Not symmetric, so
/// `(a, b)` and `(b, a)` give unrelated keys.
pub(crate) const fn hash_combine(key: u64, word: u64) -> u64 {
    mix64(key ^ mix64(word.wrapping_add(GOLDEN_GAMMA)))
}

/// φ·2^64, SplitMix64's increment.
const GOLDEN_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// `mix64(d + φ·2^64)` for the first [`TABLED_DIMENSIONS`] dimensions: the word half of
/// `hash_combine(key, d)`, which every generator evaluates once per value.
const TABLED_DIMENSIONS: usize = 256;

const fn mixed_dimensions() -> [u64; TABLED_DIMENSIONS] {
    let mut t = [0u64; TABLED_DIMENSIONS];
    let mut d = 0;
    while d < TABLED_DIMENSIONS {
        t[d] = mix64((d as u64).wrapping_add(GOLDEN_GAMMA));
        d += 1;
    }
    t
}

pub(crate) static MIXED_DIMENSIONS: [u64; TABLED_DIMENSIONS] = mixed_dimensions();

/// `hash_combine(key, dimension as u64)`, bitwise, with the word's mix looked up for the low
/// dimensions (one `mix64` per value instead of two).
#[inline(always)]
pub(crate) fn hash_dimension(key: u64, dimension: u32) -> u64 {
    let word = match MIXED_DIMENSIONS.get(dimension as usize) {
        Some(&w) => w,
        None => mix64((dimension as u64).wrapping_add(GOLDEN_GAMMA)),
    };
    mix64(key ^ word)
}

/// The top 32 bits of a 64-bit hash.
pub(crate) const fn high32(h: u64) -> u32 {
    (h >> 32) as u32
}

/// Vegdahl's improved Laine–Karras permutation of 32-bit words (applied to bit-reversed values):
/// `x ^= x·0x3d20adea; x += s; x *= (s >> 16) | 1; x ^= x·0x05526c56; x ^= x·0x53a22864` (mod 2^32).
/// Each step is a bijection in which bit b depends only on bits ≤ b.
#[inline(always)]
pub(crate) fn laine_karras_permutation(mut x: u32, seed: u32) -> u32 {
    let [m0, m1, m2] = LAINE_KARRAS_MULTIPLIERS;
    x ^= x.wrapping_mul(m0);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(m1);
    x ^= x.wrapping_mul(m2);
    x
}

/// The constant multipliers of [`laine_karras_permutation`] (also read by the AVX2 block form,
/// `sobol::avx2`).
pub(crate) const LAINE_KARRAS_MULTIPLIERS: [u32; 3] = [0x3d20_adea, 0x0552_6c56, 0x53a2_2864];

/// Nested uniform (Owen) scramble of a 32-bit fixed-point value or index:
/// `nus(x, s) = rev(LK(rev(x), s))`. Bit 31 − b of the result is flipped by a function of the
/// bits above it only, so every elementary interval is mapped onto an elementary interval of the
/// same size: (t, m, s)-net properties survive.
#[inline]
pub(crate) fn nested_uniform_scramble(x: u32, seed: u32) -> u32 {
    laine_karras_permutation(x.reverse_bits(), seed).reverse_bits()
}

/// Element `i` of a keyed pseudo-random permutation of [0, n) (`i` is taken mod n; 0 when n ≤ 1).
pub(crate) fn permutation_element(i: u32, n: u32, key: u64) -> u32 {
    if n <= 1 {
        return 0;
    }
    let bits = 32 - (n - 1).leading_zeros();
    let mask = if bits == 32 {
        u32::MAX
    } else {
        (1u32 << bits) - 1
    };
    let shift = bits.div_ceil(2);
    let k0 = key as u32;
    let k1 = (key >> 32) as u32;
    let mut x = i % n;
    // Cycle walking: the bijection of [0, mask] is applied until the value falls back into [0, n).
    // It terminates because the orbit of a value < n returns to it.
    loop {
        x = (x ^ k0) & mask;
        x = x.wrapping_mul(k1 | 1) & mask;
        x ^= x >> shift;
        x = x.wrapping_add(k1 >> 7) & mask;
        x = x.wrapping_mul(0x85eb_ca6b) & mask;
        x ^= x >> shift;
        x = (x ^ (k0 >> 11)) & mask;
        x = x.wrapping_mul(0xc2b2_ae35) & mask;
        x ^= x >> shift;
        if x < n {
            return x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_dimension_is_hash_combine() {
        for key in [0u64, 1, 0xdead_beef_1234_5678, u64::MAX] {
            for d in (0..600u32).chain([u32::MAX - 1, u32::MAX]) {
                assert_eq!(hash_dimension(key, d), hash_combine(key, d as u64));
            }
        }
    }

    #[test]
    fn permutation_element_is_a_permutation_for_many_sizes_and_keys() {
        for n in [1u32, 2, 3, 5, 16, 17, 100, 1000, 4097] {
            for key in [0u64, 1, 0xdead_beef_1234_5678, u64::MAX] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let p = permutation_element(i, n, key) as usize;
                    assert!(p < n as usize && !seen[p], "n={n} key={key:x} i={i}");
                    seen[p] = true;
                }
            }
        }
    }

    #[test]
    fn nested_uniform_scramble_maps_elementary_intervals_to_elementary_intervals() {
        // All x sharing their top b bits must land in one interval of width 2^-b.
        for seed in [0u32, 7, 0x1234_5678] {
            for b in [1u32, 4, 9, 17] {
                let prefix = 0xa5a5_a5a5u32 & !(u32::MAX >> b);
                let first = nested_uniform_scramble(prefix, seed) >> (32 - b);
                for low in [1u32, 2, 12345, u32::MAX >> b] {
                    let x = prefix | (low & (u32::MAX >> b));
                    assert_eq!(nested_uniform_scramble(x, seed) >> (32 - b), first);
                }
            }
        }
    }
}
