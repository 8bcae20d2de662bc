//! `sobol`: Owen-scrambled Sobol' points (Burley, "Practical Hash-based Owen Scrambling", JCGT 9(4),
//! 2020), 32-bit, so indices run over all of [0, 2^32).
//!
//! Sobol': `x_{i,d} = 2^-32 · ⊕_{k : bit k of i} v_{d,k}`, the XOR of the columns of dimension d's
//! generator matrix picked by the bits of i. Dimension 0 is the van der Corput sequence (identity
//! matrix, bit reversal); dimension d ≥ 1 comes from the primitive polynomial of degree s with
//! coefficient bits a and initial odd numbers m_1..m_s of Joe & Kuo, "Constructing Sobol sequences
//! with better two-dimensional projections", SIAM J. Sci. Comput. 30 (2008), table
//! new-joe-kuo-6.21201 (its first 57 rows, published constants, © 2008 Frances Y. Kuo and Stephen
//! Joe, redistributed under their BSD-style licence with this notice). The 32 columns are built in
//! a `const fn` by the recurrence
//! `v_k = m_k 2^{32−k}` (k ≤ s), `v_k = v_{k−s} ⊕ (v_{k−s} >> s) ⊕ ⊕_{l=1}^{s−1} a_l v_{k−l}` (k > s).
//! Every dimension is a (0,1)-sequence; dimensions 0 and 1 form a (0,2)-sequence.
//!
//! Randomisation (Burley 2020, with Vegdahl's improved Laine–Karras hash): the index is shuffled,
//! `i' = nus(i, h(seed))`, then each dimension is scrambled, `x_d = nus(sobol(i', d), h(seed, d))`,
//! where `nus` is the hash-based nested uniform scramble (`rev ∘ LK ∘ rev`). Both are bijections
//! mapping aligned index blocks / elementary intervals onto aligned blocks / elementary intervals,
//! so any aligned block of 2^m indices is still a (0, m, 2)-net in dimensions 0, 1.
//!
//! Decisions:
//! - The first [`SOBOL_DIMENSIONS`] = `bounce(7)` = 58 dimensions are true Sobol' dimensions
//!   (Joe–Kuo 2-D projections are good there, and the light-position and BSDF 2-D pairs keep
//!   their joint stratification). Above, Burley's padding: independently seeded 4-D tuples
//!   (Sobol' dimensions 0–3, own index shuffle), aligned to the per-bounce blocks (tuples start at
//!   `bounce(k)` and `bounce(k) + 4`) so no 2-D pair of the dimension table straddles two tuples.
//!   Burley pads from dimension 4 on; the table here would then split the light-position pair
//!   across tuples. Each tuple is rotated so that its 2-D pair reads Sobol' dimensions 0 and 1,
//!   the (0,2)-sequence.
//! - 32-bit matrices, not 52 or 64: f32 output carries 24 bits, and 2^32 indices per pixel or
//!   per light-path block suffice. Light paths fold index bits above 32 into the seed (each block
//!   of 2^32 paths is an independent scramble; never reached in practice).
//! - No Cranley–Patterson rotation (it destroys the net structure and raises variance; Vegdahl
//!   2020), and pixels are decorrelated by the scramble seed, not by index offsets.

use super::dimensions;
use super::hash::{
    hash_combine, hash_dimension, high32, laine_karras_permutation, nested_uniform_scramble,
};
use super::u32_to_unit_f32;

#[cfg(target_arch = "x86_64")]
mod avx2;

/// Dimensions taken from true Sobol' generator matrices; higher ones are padded.
pub const SOBOL_DIMENSIONS: u32 = dimensions::bounce(7);

// Padding tuples of 4 must start at a per-bounce block boundary (see the module doc).
const _: () = assert!((SOBOL_DIMENSIONS - dimensions::BOUNCE_BASE) % 4 == 0);
const _: () = assert!(dimensions::PER_BOUNCE % 4 == 0);

/// Joe–Kuo (s, a, m_1..m_s) for Sobol' dimensions 1, 2, … (rows d = 2.. of new-joe-kuo-6.21201).
const JOE_KUO: [(u32, u32, &[u32]); SOBOL_DIMENSIONS as usize - 1] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
    (5, 14, &[1, 3, 5, 5, 31]),
    (6, 1, &[1, 3, 3, 9, 7, 49]),
    (6, 13, &[1, 1, 1, 15, 21, 21]),
    (6, 16, &[1, 3, 1, 13, 27, 49]),
    (6, 19, &[1, 1, 1, 15, 7, 5]),
    (6, 22, &[1, 3, 1, 15, 13, 25]),
    (6, 25, &[1, 1, 5, 5, 19, 61]),
    (7, 1, &[1, 3, 7, 11, 23, 15, 103]),
    (7, 4, &[1, 3, 7, 13, 13, 15, 69]),
    (7, 7, &[1, 1, 3, 13, 7, 35, 63]),
    (7, 8, &[1, 3, 5, 9, 1, 25, 53]),
    (7, 14, &[1, 3, 1, 13, 9, 35, 107]),
    (7, 19, &[1, 3, 1, 5, 27, 61, 31]),
    (7, 21, &[1, 1, 5, 11, 19, 41, 61]),
    (7, 28, &[1, 3, 5, 3, 3, 13, 69]),
    (7, 31, &[1, 1, 7, 13, 1, 19, 1]),
    (7, 32, &[1, 3, 7, 5, 13, 19, 59]),
    (7, 37, &[1, 1, 3, 9, 25, 29, 41]),
    (7, 41, &[1, 3, 5, 13, 23, 1, 55]),
    (7, 42, &[1, 3, 7, 3, 13, 59, 17]),
    (7, 50, &[1, 3, 1, 3, 5, 53, 69]),
    (7, 55, &[1, 1, 5, 5, 23, 33, 13]),
    (7, 56, &[1, 1, 7, 7, 1, 61, 123]),
    (7, 59, &[1, 1, 7, 9, 13, 61, 49]),
    (7, 62, &[1, 3, 3, 5, 3, 55, 33]),
    (8, 14, &[1, 3, 1, 15, 31, 13, 49, 245]),
    (8, 21, &[1, 3, 5, 15, 31, 59, 63, 97]),
    (8, 22, &[1, 3, 1, 11, 11, 11, 77, 249]),
    (8, 38, &[1, 3, 1, 11, 27, 43, 71, 9]),
    (8, 47, &[1, 1, 7, 15, 21, 11, 81, 45]),
    (8, 49, &[1, 3, 7, 3, 25, 31, 65, 79]),
    (8, 50, &[1, 3, 1, 1, 19, 11, 3, 205]),
    (8, 52, &[1, 1, 5, 9, 19, 21, 29, 157]),
    (8, 56, &[1, 3, 7, 11, 1, 33, 89, 185]),
    (8, 67, &[1, 3, 3, 3, 15, 9, 79, 71]),
    (8, 70, &[1, 3, 7, 11, 15, 39, 119, 27]),
    (8, 84, &[1, 1, 3, 1, 11, 31, 97, 225]),
    (8, 97, &[1, 1, 1, 3, 23, 43, 57, 177]),
    (8, 103, &[1, 3, 7, 7, 17, 17, 37, 71]),
    (8, 115, &[1, 3, 1, 5, 27, 63, 123, 213]),
    (8, 122, &[1, 1, 3, 5, 11, 43, 53, 133]),
    (9, 8, &[1, 3, 5, 5, 29, 17, 47, 173, 479]),
    (9, 13, &[1, 3, 3, 11, 3, 1, 109, 9, 69]),
    (9, 16, &[1, 1, 1, 5, 17, 39, 23, 5, 343]),
    (9, 22, &[1, 3, 1, 5, 25, 15, 31, 103, 499]),
    (9, 25, &[1, 1, 1, 11, 11, 17, 63, 105, 183]),
];

/// The generator matrices, column k of dimension d being `v_{d,k+1}` as a 32-bit fixed-point number.
const fn generator_matrices() -> [[u32; 32]; SOBOL_DIMENSIONS as usize] {
    let mut v = [[0u32; 32]; SOBOL_DIMENSIONS as usize];
    let mut k = 0;
    while k < 32 {
        v[0][k] = 1u32 << (31 - k);
        k += 1;
    }
    let mut d = 1;
    while d < SOBOL_DIMENSIONS as usize {
        let (s, a, m) = JOE_KUO[d - 1];
        let s = s as usize;
        let mut k = 0;
        while k < 32 {
            if k < s {
                v[d][k] = m[k] << (31 - k);
            } else {
                let mut x = v[d][k - s] ^ (v[d][k - s] >> s);
                let mut l = 1;
                while l < s {
                    if (a >> (s - 1 - l)) & 1 == 1 {
                        x ^= v[d][k - l];
                    }
                    l += 1;
                }
                v[d][k] = x;
            }
            k += 1;
        }
        d += 1;
    }
    v
}

static GENERATOR_MATRICES: [[u32; 32]; SOBOL_DIMENSIONS as usize] = generator_matrices();

/// Unscrambled Sobol' point `index` in `dimension` as a 32-bit fixed-point fraction, `None` for a
/// dimension ≥ [`SOBOL_DIMENSIONS`].
pub fn sobol(index: u32, dimension: u32) -> Option<u32> {
    (dimension < SOBOL_DIMENSIONS).then(|| sobol_unchecked(index, dimension as usize))
}

/// XOR of the generator columns selected by the set bits of `index` (dimension in range): the
/// definition, one column per set bit. The streams read [`reversed_sobol`] instead; tests check
/// that the two agree.
#[inline]
fn sobol_unchecked(index: u32, dimension: usize) -> u32 {
    if dimension == 0 {
        return index.reverse_bits();
    }
    let columns = &GENERATOR_MATRICES[dimension];
    let mut x = 0;
    let mut i = index;
    while i != 0 {
        x ^= columns[i.trailing_zeros() as usize];
        i &= i - 1;
    }
    x
}

/// `rev(sobol(i, d))` for every byte value of every byte of the index: entry `[b][v][d]` is the
/// XOR of the bit-reversed columns `8b + j` of dimension d over the set bits j of v. Why: the
/// scramble starts by reversing the Sobol' value ([`nested_uniform_scramble`] = rev ∘ LK ∘ rev),
/// and reversal is linear over GF(2), so reversed columns give `rev(sobol(i, d))` directly; and
/// the shuffled index of a stream is a random 32-bit word, so the one-column-per-set-bit loop
/// ran ~16 times with an unpredictable exit. Four lookups and three XORs replace it (profile in
/// docs/performance.md). Built at compile time (one XOR per entry).
/// Dimension is the innermost index: a stream's index is fixed, so all its dimensions read the
/// same four rows (16 cache lines in all), where dimension-major tables put each value's four
/// words in four lines of their own (docs/performance.md, "Eleventh round"); and eight
/// consecutive dimensions are one 256-bit load for the AVX2 block form ([`avx2`], "Twelfth
/// round"). Rows are padded to [`ROW`] words (256 KiB in all) so that a row is four whole lines
/// and its offset a shift.
type ByteTables = Aligned<[[[u32; ROW]; 256]; 4]>;

/// Words per row of the byte tables: the Sobol' dimensions, padded to a power of two.
const ROW: usize = (SOBOL_DIMENSIONS as usize).next_power_of_two();

/// Cache-line alignment for the byte tables.
#[repr(align(64))]
struct Aligned<T>(T);

const fn reversed_byte_tables() -> ByteTables {
    let v = generator_matrices();
    let mut t = [[[0u32; ROW]; 256]; 4];
    let mut b = 0;
    while b < 4 {
        let mut value = 1usize;
        while value < 256 {
            // The entry of `value` is that of `value` without its lowest bit, plus that bit's column.
            let low = value.trailing_zeros() as usize;
            let mut d = 0;
            while d < SOBOL_DIMENSIONS as usize {
                t[b][value][d] = t[b][value & (value - 1)][d] ^ v[d][8 * b + low].reverse_bits();
                d += 1;
            }
            value += 1;
        }
        b += 1;
    }
    Aligned(t)
}

static REVERSED_BYTE_TABLES: ByteTables = reversed_byte_tables();

/// `rev(sobol(index, dimension))` (dimension in range), by the byte tables.
#[inline(always)]
fn reversed_sobol(index: u32, dimension: usize) -> u32 {
    if dimension == 0 {
        // Dimension 0 is rev(i): its reversal is the index itself.
        return index;
    }
    if dimension == 1 {
        return reversed_sobol_1(index);
    }
    let [t0, t1, t2, t3] = &REVERSED_BYTE_TABLES.0;
    let [b0, b1, b2, b3] = index.to_le_bytes();
    (t0[b0 as usize][dimension] ^ t1[b1 as usize][dimension])
        ^ (t2[b2 as usize][dimension] ^ t3[b3 as usize][dimension])
}

/// `rev(sobol(index, 1))` without the tables. Dimension 1's columns are the rows of Pascal's
/// triangle mod 2 (s = 1, a = 0, m₁ = 1: v_k = v_{k−1} ⊕ v_{k−1}/2), so by Lucas's theorem bit b
/// of the reversed value is the XOR of the index bits a whose binary digits include b's (b ⊆ a):
/// the superset transform over GF(2), five masked shift-XORs. Why: the camera ray's film point
/// reads dimensions 0 and 1 of every sample, and dimension 1 was its only table lookups, four
/// rows of a random shuffled index (docs/performance.md, "Nineteenth round").
#[inline(always)]
fn reversed_sobol_1(index: u32) -> u32 {
    let mut x = index;
    x ^= (x >> 1) & 0x5555_5555;
    x ^= (x >> 2) & 0x3333_3333;
    x ^= (x >> 4) & 0x0f0f_0f0f;
    x ^= (x >> 8) & 0x00ff_00ff;
    x ^= (x >> 16) & 0x0000_ffff;
    x
}

/// Tag hashed with the key to seed the index shuffle (any constant distinct from dimensions).
const INDEX_SHUFFLE: u64 = 0x5348_5546_464c_4500;
/// Offset separating padding-tuple keys from dimension keys.
const PADDING_TUPLE: u64 = 1 << 40;

/// Owen-scrambled Sobol' point `index` in `dimension` for scramble `key`, as 32-bit fixed point.
/// Dimensions ≥ [`SOBOL_DIMENSIONS`] are padded with independently scrambled 4-D tuples.
#[inline]
pub fn owen_scrambled_sobol(index: u32, dimension: u32, key: u64) -> u32 {
    if dimension < SOBOL_DIMENSIONS {
        let shuffled = nested_uniform_scramble(index, high32(hash_combine(key, INDEX_SHUFFLE)));
        scrambled_dimension(shuffled, dimension as usize, key)
    } else {
        let padded = dimension - SOBOL_DIMENSIONS;
        let tuple_first = dimension - padded % 4;
        let tuple_key = hash_combine(key, PADDING_TUPLE + (padded / 4) as u64);
        let shuffled =
            nested_uniform_scramble(index, high32(hash_combine(tuple_key, INDEX_SHUFFLE)));
        // Rotate the tuple so that its 2-D pair (if any) reads Sobol' dimensions 0 and 1.
        let pair_offset = (0..3)
            .find(|&c| dimensions::pair_start(tuple_first + c) == Some(tuple_first + c))
            .unwrap_or(0);
        let sobol_dimension = (padded % 4 + 4 - pair_offset) % 4;
        scrambled_dimension(shuffled, sobol_dimension as usize, tuple_key)
    }
}

/// `nus(sobol(i', d), h(key, d))` = `rev(LK(rev(sobol(i', d)), h(key, d)))`, with the inner
/// reversal folded into the tables.
#[inline(always)]
fn scrambled_dimension(shuffled_index: u32, dimension: usize, key: u64) -> u32 {
    laine_karras_permutation(
        reversed_sobol(shuffled_index, dimension),
        high32(hash_dimension(key, dimension as u32)),
    )
    .reverse_bits()
}

/// The stream of one pixel sample or light path: index and the key of its scramble. The shuffled
/// index of the true Sobol' dimensions is computed once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SobolStream {
    index: u32,
    shuffled_index: u32,
    key: u64,
}

impl SobolStream {
    pub(crate) fn new(index: u32, key: u64) -> Self {
        SobolStream {
            index,
            shuffled_index: nested_uniform_scramble(
                index,
                high32(hash_combine(key, INDEX_SHUFFLE)),
            ),
            key,
        }
    }

    /// Value of true Sobol' dimension `dimension` (< [`SOBOL_DIMENSIONS`]): [`Self::sample`]'s
    /// common case, small enough to inline everywhere.
    #[inline(always)]
    pub(crate) fn sample_sobol_dimension(&self, dimension: u32) -> f32 {
        u32_to_unit_f32(scrambled_dimension(
            self.shuffled_index,
            dimension as usize,
            self.key,
        ))
    }

    /// Prefetches the cache lines of the byte tables that `dimension` (a true Sobol' one, above
    /// 1) reads for this stream's shuffled index: one line in each of the four tables, which
    /// also holds the seven dimensions after it up to the line's end. The rows of a random
    /// index are rarely in the first-level cache, and a sample's first lookup waited for them
    /// (docs/performance.md, "Nineteenth round").
    #[inline(always)]
    pub(crate) fn prefetch(&self, dimension: u32) {
        #[cfg(target_arch = "x86_64")]
        if (2..SOBOL_DIMENSIONS).contains(&dimension) {
            let bytes = self.shuffled_index.to_le_bytes();
            for (table, byte) in REVERSED_BYTE_TABLES.0.iter().zip(bytes) {
                let line: *const u32 = &table[byte as usize][dimension as usize];
                // SAFETY: a prefetch reads nothing and cannot fault; the address is in the table.
                #[allow(unsafe_code)]
                unsafe {
                    std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                        line.cast(),
                    )
                };
            }
        }
    }

    /// Value of dimension `dimension`: a true Sobol' dimension, or a padded one.
    #[inline]
    pub(crate) fn sample(&self, dimension: u32) -> f32 {
        if dimension < SOBOL_DIMENSIONS {
            self.sample_sobol_dimension(dimension)
        } else {
            u32_to_unit_f32(owen_scrambled_sobol(self.index, dimension, self.key))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::is_base2_net;
    use super::*;

    #[test]
    fn first_points_of_dimension_one_follow_the_recurrence() {
        // s = 1, a = 0, m = 1: v_1 = 1/2, v_k = v_{k-1} ⊕ v_{k-1}/2, so v = 0.1, 0.11, 0.101, 0.1111 (binary).
        let x: Vec<f64> = (0..8)
            .map(|i| sobol(i, 1).unwrap_or(0) as f64 / 4_294_967_296.0)
            .collect();
        assert_eq!(x, [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875]);
        assert_eq!(sobol(3, SOBOL_DIMENSIONS), None);
    }

    #[test]
    fn dimension_one_by_its_transform_is_the_definition() {
        // Every index below 2^16, and then the high bits.
        for i in (0..1u32 << 16).chain((0..1u32 << 16).map(|k| k.wrapping_mul(0x9e37_79b9))) {
            assert_eq!(
                reversed_sobol_1(i),
                sobol_unchecked(i, 1).reverse_bits(),
                "i={i:#x}"
            );
        }
    }

    #[test]
    fn byte_tables_give_the_reversed_definition() {
        let indices = [0u32, 1, 2, 3, 255, 256, 0x8000_0000, 0xdead_beef, u32::MAX];
        for d in 0..SOBOL_DIMENSIONS as usize {
            for i in indices
                .into_iter()
                .chain((0..2000u32).map(|k| k.wrapping_mul(0x9e37_79b9)))
            {
                assert_eq!(
                    reversed_sobol(i, d),
                    sobol_unchecked(i, d).reverse_bits(),
                    "d={d} i={i:#x}"
                );
            }
        }
    }

    #[test]
    fn every_dimension_is_a_0_1_sequence() {
        // Unit upper-triangular matrices: 2^m consecutive aligned indices hit each 2^-m interval once.
        for d in 0..SOBOL_DIMENSIONS {
            for (m, start) in [(6u32, 0u32), (10, 0), (10, 7 << 10)] {
                let mut hit = vec![false; 1 << m];
                for i in start..start + (1 << m) {
                    let cell = sobol_unchecked(i, d as usize) >> (32 - m);
                    assert!(!hit[cell as usize], "dimension {d}, m {m}");
                    hit[cell as usize] = true;
                }
            }
        }
    }

    #[test]
    fn dimensions_0_and_1_are_a_0_2_sequence_with_and_without_scrambling() {
        for m in [2u32, 5, 8, 11, 14] {
            for block in [0u32, 3, (1u32 << (32 - m)) - 1] {
                let start = block << m;
                let plain: Vec<(u32, u32)> = (start..=start + ((1 << m) - 1))
                    .map(|i| (sobol_unchecked(i, 0), sobol_unchecked(i, 1)))
                    .collect();
                assert!(is_base2_net(&plain, m), "plain m={m} block={block}");
                for key in [1u64, 0xfeed_f00d] {
                    let scrambled: Vec<(u32, u32)> = (start..=start + ((1 << m) - 1))
                        .map(|i| {
                            (
                                owen_scrambled_sobol(i, 0, key),
                                owen_scrambled_sobol(i, 1, key),
                            )
                        })
                        .collect();
                    assert!(is_base2_net(&scrambled, m), "scrambled m={m} block={block}");
                }
            }
        }
    }

    #[test]
    fn padded_tuples_keep_their_2d_pairs_stratified() {
        // Light position of bounce 9 and BSDF direction of bounce 12 are padded dimensions.
        let pairs = [
            dimensions::bounce(9) + dimensions::LIGHT_POSITION,
            dimensions::bounce(12) + dimensions::BSDF_DIRECTION,
        ];
        for first in pairs {
            assert!(first >= SOBOL_DIMENSIONS);
            let points: Vec<(u32, u32)> = (0..1u32 << 10)
                .map(|i| {
                    (
                        owen_scrambled_sobol(i, first, 5),
                        owen_scrambled_sobol(i, first + 1, 5),
                    )
                })
                .collect();
            // The pair reads Sobol' dimensions 0 and 1 of its tuple: 2^10 points fill 32×32 cells once.
            let mut cells = vec![0u32; 1 << 10];
            for (x, y) in &points {
                cells[((x >> 27) << 5 | (y >> 27)) as usize] += 1;
            }
            assert!(cells.iter().all(|&c| c == 1), "pair at {first}");
        }
    }
}
