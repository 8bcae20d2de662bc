//! Eight consecutive true Sobol' dimensions of one stream at once, in AVX2 lanes: a camera-path
//! bounce block of the dimension table ([`crate::sampling::dimensions`]) is eight dimensions,
//! and a diffuse vertex of the path tracer reads five or six of them.
//!
//! Each lane computes what [`SobolStream::sample_sobol_dimension`] computes for its dimension,
//! bitwise (test `block_is_bitwise_the_values_one_by_one`):
//! `x_d = 2^-24 ⌊rev(LK(rev(sobol(i', d)), s_d)) / 2^8⌋` with the scramble seed
//! `s_d = high32(mix64(key ⊕ mix64(d + φ)))`. Why it pays: the stream's shuffled index i' is the
//! same for all eight, so the byte-table rows of its four index bytes hold the eight dimensions'
//! words side by side (the tables keep the dimension innermost), and everything after that is
//! lane-wise. AVX2 has no 64-bit multiply, so `mix64`'s two products are built from 32 × 32-bit
//! ones; the bit reversal is a byte shuffle and two nibble look-ups.
#![allow(unsafe_code)]

use super::{SobolStream, REVERSED_BYTE_TABLES, SOBOL_DIMENSIONS};
use crate::sampling::hash::{LAINE_KARRAS_MULTIPLIERS, MIX64_MULTIPLIERS, MIXED_DIMENSIONS};
use std::arch::x86_64::*;

/// `a · m mod 2^64` in four 64-bit lanes: `lo(a)·lo(m) + 2^32 (hi(a)·lo(m) + lo(a)·hi(m))`.
#[inline]
#[target_feature(enable = "avx2")]
fn wrapping_mul_u64(a: __m256i, m: u64) -> __m256i {
    let m_low = _mm256_set1_epi64x((m & 0xffff_ffff) as i64);
    let m_high = _mm256_set1_epi64x((m >> 32) as i64);
    let cross = _mm256_add_epi64(
        _mm256_mul_epu32(_mm256_srli_epi64::<32>(a), m_low),
        _mm256_mul_epu32(a, m_high),
    );
    _mm256_add_epi64(_mm256_mul_epu32(a, m_low), _mm256_slli_epi64::<32>(cross))
}

/// [`crate::sampling::hash::mix64`] of `key ⊕ words` in four 64-bit lanes.
#[inline]
#[target_feature(enable = "avx2")]
fn mix64_x4(key: __m256i, words: __m256i) -> __m256i {
    let [m0, m1] = MIX64_MULTIPLIERS;
    let z = _mm256_xor_si256(key, words);
    let z = wrapping_mul_u64(_mm256_xor_si256(z, _mm256_srli_epi64::<30>(z)), m0);
    let z = wrapping_mul_u64(_mm256_xor_si256(z, _mm256_srli_epi64::<27>(z)), m1);
    _mm256_xor_si256(z, _mm256_srli_epi64::<31>(z))
}

/// `x ⊕ x·m` (mod 2^32) in eight lanes: a step of the Laine–Karras permutation.
#[inline]
#[target_feature(enable = "avx2")]
fn xor_product(x: __m256i, m: u32) -> __m256i {
    _mm256_xor_si256(x, _mm256_mullo_epi32(x, _mm256_set1_epi32(m as i32)))
}

/// Eight 32-bit words of `words` from `first` on.
#[inline]
#[target_feature(enable = "avx2")]
fn load8_u32(words: &[u32], first: usize) -> __m256i {
    let eight = &words[first..first + 8];
    // SAFETY: `eight` is 8 initialised u32 = 32 bytes; the load has no alignment requirement.
    unsafe { _mm256_loadu_si256(eight.as_ptr().cast()) }
}

/// Four 64-bit words of `words` from `first` on.
#[inline]
#[target_feature(enable = "avx2")]
fn load4_u64(words: &[u64], first: usize) -> __m256i {
    let four = &words[first..first + 4];
    // SAFETY: `four` is 4 initialised u64 = 32 bytes; the load has no alignment requirement.
    unsafe { _mm256_loadu_si256(four.as_ptr().cast()) }
}

/// Bits of each 32-bit lane in reverse order (`u32::reverse_bits`).
#[inline]
#[target_feature(enable = "avx2")]
fn reverse_bits_x8(x: __m256i) -> __m256i {
    #[rustfmt::skip]
    let bytes = _mm256_shuffle_epi8(x, _mm256_setr_epi8(
        3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12,
        3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12,
    ));
    // rev4(n) for the 16 nibbles, and the same moved to the high nibble.
    #[rustfmt::skip]
    let reversed = _mm256_setr_epi8(
        0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15,
        0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15,
    );
    let reversed_high = _mm256_slli_epi16::<4>(reversed);
    let nibble = _mm256_set1_epi8(0x0f);
    let low = _mm256_and_si256(bytes, nibble);
    let high = _mm256_and_si256(_mm256_srli_epi16::<4>(bytes), nibble);
    _mm256_or_si256(
        _mm256_shuffle_epi8(reversed_high, low),
        _mm256_shuffle_epi8(reversed, high),
    )
}

impl SobolStream {
    /// Values of dimensions `first .. first + 8` (all below [`SOBOL_DIMENSIONS`]), each bitwise
    /// [`SobolStream::sample_sobol_dimension`]. Panics past the true dimensions (the caller,
    /// [`crate::sampling::SampleStream::block8`], checks).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn block8(&self, first: u32) -> [f32; 8] {
        assert!(first <= SOBOL_DIMENSIONS - 8);
        let d = first as usize;
        // s_d for the eight dimensions: mix64 in two halves of four 64-bit lanes, then the high
        // words in dimension order (shuffle_ps takes the odd words of each 128-bit half,
        // giving dimensions 0 1 4 5 | 2 3 6 7; the 64-bit permute restores 0 … 7).
        let key = _mm256_set1_epi64x(self.key as i64);
        let low = mix64_x4(key, load4_u64(&MIXED_DIMENSIONS, d));
        let high = mix64_x4(key, load4_u64(&MIXED_DIMENSIONS, d + 4));
        let odd_words =
            _mm256_shuffle_ps::<0b11_01_11_01>(_mm256_castsi256_ps(low), _mm256_castsi256_ps(high));
        let seeds = _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_castps_si256(odd_words));
        self.block8_with_seeds(d, seeds)
    }

    /// [`SobolStream::block8`] with the eight seeds' `mix64` in one 512-bit register of 64-bit
    /// lanes, whose multiplies AVX-512DQ has (`vpmullq`; AVX2 builds each from three 32-bit
    /// ones): bitwise the same values (test below). For callers compiled for AVX-512 (the path
    /// tracer's wavefront), into which it is inlined.
    #[inline]
    #[target_feature(enable = "avx2,avx512f,avx512dq,avx512vl")]
    pub(crate) fn block8_avx512(&self, first: u32) -> [f32; 8] {
        assert!(first <= SOBOL_DIMENSIONS - 8);
        let d = first as usize;
        let [m0, m1] = MIX64_MULTIPLIERS;
        let eight = &MIXED_DIMENSIONS[d..d + 8];
        // SAFETY: `eight` is 8 initialised u64 = 64 bytes; the load has no alignment requirement.
        let words = unsafe { _mm512_loadu_si512(eight.as_ptr().cast()) };
        let z = _mm512_xor_si512(_mm512_set1_epi64(self.key as i64), words);
        let z = _mm512_xor_si512(z, _mm512_srli_epi64::<30>(z));
        let z = _mm512_mullo_epi64(z, _mm512_set1_epi64(m0 as i64));
        let z = _mm512_xor_si512(z, _mm512_srli_epi64::<27>(z));
        let z = _mm512_mullo_epi64(z, _mm512_set1_epi64(m1 as i64));
        let z = _mm512_xor_si512(z, _mm512_srli_epi64::<31>(z));
        // The high words, in dimension order.
        let seeds = _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(z));
        self.block8_with_seeds(d, seeds)
    }

    /// The rest of [`SobolStream::block8`], from the dimensions' scramble seeds on.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn block8_with_seeds(&self, d: usize, seeds: __m256i) -> [f32; 8] {
        // rev(sobol(i', d)): the XOR of the rows of the index's four bytes.
        let [t0, t1, t2, t3] = &REVERSED_BYTE_TABLES.0;
        let [b0, b1, b2, b3] = self.shuffled_index.to_le_bytes();
        let x = _mm256_xor_si256(
            _mm256_xor_si256(
                load8_u32(&t0[b0 as usize], d),
                load8_u32(&t1[b1 as usize], d),
            ),
            _mm256_xor_si256(
                load8_u32(&t2[b2 as usize], d),
                load8_u32(&t3[b3 as usize], d),
            ),
        );

        // The Laine–Karras permutation, lane-wise as in `laine_karras_permutation`.
        let [m0, m1, m2] = LAINE_KARRAS_MULTIPLIERS;
        let x = _mm256_add_epi32(xor_product(x, m0), seeds);
        let odd = _mm256_or_si256(_mm256_srli_epi32::<16>(seeds), _mm256_set1_epi32(1));
        let x = xor_product(xor_product(_mm256_mullo_epi32(x, odd), m1), m2);

        // rev, then `u32_to_unit_f32`: the top 24 bits, exact in f32, times 2^-24.
        let top = _mm256_srli_epi32::<8>(reverse_bits_x8(x));
        let values = _mm256_mul_ps(_mm256_cvtepi32_ps(top), _mm256_set1_ps(1.0 / 16_777_216.0));
        let mut out = [0.0f32; 8];
        // SAFETY: `out` is 8 f32 = 32 bytes; the store has no alignment requirement.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), values) };
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_is_bitwise_the_values_one_by_one() {
        if !crate::simd::avx2_fma() {
            eprintln!("no AVX2 here: the block form is never used, nothing to compare");
            return;
        }
        let keys = [0u64, 1, 0xfeed_f00d, u64::MAX, 0x9e37_79b9_7f4a_7c15];
        for key in keys {
            for index in (0..300u32).chain([u32::MAX, 0x8000_0000, 0xdead_beef]) {
                let stream = SobolStream::new(index.wrapping_mul(0x2c1b_3c6d), key);
                for first in 0..=SOBOL_DIMENSIONS - 8 {
                    // SAFETY: the CPU has AVX2 (checked above), and AVX-512 where the wide
                    // form is called.
                    let block = unsafe { stream.block8(first) };
                    if crate::simd::avx512() {
                        let wide = unsafe { stream.block8_avx512(first) };
                        assert_eq!(wide.map(f32::to_bits), block.map(f32::to_bits));
                    }
                    for (j, value) in block.into_iter().enumerate() {
                        let one = stream.sample_sobol_dimension(first + j as u32);
                        assert_eq!(
                            value.to_bits(),
                            one.to_bits(),
                            "key {key:#x} index {index} dimension {}",
                            first as usize + j
                        );
                    }
                }
            }
        }
    }
}
