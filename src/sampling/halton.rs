//! `halton`: the Halton sequence with per-digit permutations (scrambled Halton), enumerated per
//! pixel through the film as pbrt-v4's `HaltonSampler` does.
//!
//! Radical inverse: `i = Σ_k d_k(i) b^k`  ⇒  `Φ_b(i) = Σ_k d_k(i) b^{−k−1}`; Halton point i is
//! `(Φ_2(i), Φ_3(i), Φ_5(i), …)`, dimension d using the d-th prime (table built by a `const fn`
//! sieve, [`HALTON_DIMENSIONS`] primes). Scrambled: `Φ_b^π(i) = Σ_k π_k(d_k(i)) b^{−k−1}` with one
//! permutation per (dimension, digit index k), applied to the leading zero digits too (π_k(0) ≠ 0
//! in general), up to the digit where `b^{−k}` drops below f32 resolution.
//!
//! Per-pixel enumeration (Grünschloß, Raab, Keller 2012; pbrt-v4): the first two dimensions are
//! scaled to the film, `(Φ_2(i)·2^j, Φ_3(i)·3^k)` with `2^j ≥ width`, `3^k ≥ height`. Pixel (x, y)
//! then owns exactly the indices `i ≡ i_p (mod 2^j·3^k)`, where `i_p mod 2^j` reverses the j binary
//! digits of x, `i_p mod 3^k` the k ternary digits of y, combined by the Chinese remainder theorem.
//! Sample s of the pixel is `i = s·2^j 3^k + i_p` and its in-pixel position is
//! `(Φ_2(i >> j), Φ_3(⌊i / 3^k⌋))`. Every pixel reads one global sequence, so neighbouring pixels
//! are decorrelated by construction and all dimensions ≥ 2 are stratified over the whole film.
//!
//! Where this differs from pbrt-v4, and why:
//! - Digit permutations are random affine maps `π_k(d) = (a_k d + c_k) mod b`, `a_k ≠ 0` (random
//!   linear scrambling with a digital shift, Matoušek 1998), with `a_k, c_k` hashed from (seed,
//!   dimension, k) on the fly. pbrt-v4 stores uniformly random permutation tables per sampler;
//!   hashing needs no memory, keeps [`super::Sampler`] a `Copy` value and is exactly the set of all
//!   permutations for b ≤ 3. Base 2 uses the equivalent 32-bit XOR with a hashed mask.
//! - No 128-pixel cap on 2^j and 3^k (pbrt-v4 tiles the film every 128 pixels, so pixels 128
//!   apart repeat each other's higher dimensions). Here the scales are capped only at 2^16 and
//!   3^10 so that `s·stride + i_p` stays below 2^64 for every u32 sample index s.
//! - Digits are taken while `b^K ≤ 2^32` and only as far as needed for 24 bits (`b^K ≥ 2^24` or
//!   the largest K with `b^K ≤ 2^32`, which gives at least 21 bits for the few primes between
//!   1626 and 4096): one 32-bit digit loop with divisions by precomputed reciprocals (Lemire,
//!   Kaser, Kurz, "Faster remainder by direct computation", 2019).
//! - Dimensions ≥ [`HALTON_DIMENSIONS`] are padded with hashed pseudo-random values (high
//!   prime bases are poorly distributed anyway).

use super::hash::{hash_combine, hash_dimension, high32, mix64};
use super::u32_to_unit_f32;

/// Number of Halton dimensions (primes); higher dimensions are padded pseudo-randomly.
pub const HALTON_DIMENSIONS: u32 = 1024;

/// Largest scale exponents of the per-pixel enumeration: `2^16 · 3^10 < 2^32`.
const MAX_EXPONENT_2: u32 = 16;
const MAX_EXPONENT_3: u32 = 10;

/// What the digit loop needs of one prime base.
#[derive(Clone, Copy, Debug)]
struct Base {
    base: u32,
    /// Digits taken, K.
    digits: u32,
    /// b^K ≤ 2^32.
    power: u64,
    /// Lemire's reciprocal `⌊(2^64 − 1)/b⌋ + 1`.
    reciprocal: u64,
    /// 1 / b^K.
    inverse_power: f64,
}

const fn is_prime(n: u32) -> bool {
    if n < 2 {
        return false;
    }
    let mut f = 2;
    while f * f <= n {
        if n % f == 0 {
            return false;
        }
        f += 1;
    }
    true
}

const fn base_table() -> [Base; HALTON_DIMENSIONS as usize] {
    let empty = Base {
        base: 0,
        digits: 0,
        power: 0,
        reciprocal: 0,
        inverse_power: 0.0,
    };
    let mut table = [empty; HALTON_DIMENSIONS as usize];
    let mut count = 0;
    let mut n = 2u32;
    while count < HALTON_DIMENSIONS as usize {
        if is_prime(n) {
            let b = n as u64;
            let mut digits = 0;
            let mut power = 1u64;
            while power < (1 << 24) && power * b <= (1 << 32) {
                power *= b;
                digits += 1;
            }
            table[count] = Base {
                base: n,
                digits,
                power,
                reciprocal: u64::MAX / b + 1,
                inverse_power: 1.0 / power as f64,
            };
            count += 1;
        }
        n += 1;
    }
    table
}

static BASES: [Base; HALTON_DIMENSIONS as usize] = base_table();

/// The prime base of Halton dimension `dimension`, `None` beyond [`HALTON_DIMENSIONS`].
pub fn prime(dimension: u32) -> Option<u32> {
    BASES.get(dimension as usize).map(|b| b.base)
}

/// `⌊n / b⌋` and `n mod b` from the reciprocal `⌊(2^64−1)/b⌋ + 1` (exact for 32-bit n and b).
#[inline]
fn div_rem(n: u32, base: &Base) -> (u32, u32) {
    let q = ((base.reciprocal as u128 * n as u128) >> 64) as u32;
    let low = base.reciprocal.wrapping_mul(n as u64);
    let r = ((low as u128 * base.base as u128) >> 64) as u32;
    (q, r)
}

/// `⌊x·n / 2^32⌋`: a 32-bit hash reduced to [0, n) without division.
#[inline]
fn reduce(x: u32, n: u32) -> u32 {
    ((x as u64 * n as u64) >> 32) as u32
}

/// Radical inverse `Φ_b(i) = Σ_k d_k(i) b^{−k−1}` in f64, `None` for b < 2.
pub fn radical_inverse(base: u32, index: u64) -> Option<f64> {
    if base < 2 {
        return None;
    }
    let b = base as u64;
    let (mut i, mut reversed, mut scale) = (index, 0.0f64, 1.0f64);
    while i > 0 {
        scale /= base as f64;
        reversed += (i % b) as f64 * scale;
        i /= b;
    }
    Some(reversed)
}

/// The index whose first `digits` base-b digits, reversed, are those of `value`:
/// `Φ_b(result)·b^digits = value` for `value < b^digits`. `None` for b < 2 or on overflow.
pub fn inverse_radical_inverse(base: u32, mut value: u64, digits: u32) -> Option<u64> {
    if base < 2 {
        return None;
    }
    let b = base as u64;
    let mut index = 0u64;
    for _ in 0..digits {
        index = index.checked_mul(b)?.checked_add(value % b)?;
        value /= b;
    }
    Some(index)
}

/// Scrambled radical inverse `Φ_b^π(i)` of Halton dimension `dimension` (base = its prime), with
/// the digit permutations of `key`, as a 32-bit fixed-point fraction (floor). `None` for a
/// dimension ≥ [`HALTON_DIMENSIONS`].
pub fn scrambled_radical_inverse(dimension: u32, index: u64, key: u64) -> Option<u32> {
    let base = BASES.get(dimension as usize)?;
    Some(scrambled_fixed_point(
        base,
        index,
        hash_combine(key, dimension as u64),
    ))
}

#[inline]
fn scrambled_fixed_point(base: &Base, index: u64, permutation_key: u64) -> u32 {
    if base.base == 2 {
        // π_k(d) = d ⊕ c_k: all permutations of {0, 1}, one mask bit per digit.
        return (index as u32).reverse_bits() ^ high32(permutation_key);
    }
    let mut rest = if index < base.power {
        index as u32
    } else {
        (index % base.power) as u32
    };
    let mut reversed = 0u64;
    let mut h = permutation_key;
    for _ in 0..base.digits {
        let (q, digit) = div_rem(rest, base);
        rest = q;
        // Per-digit affine permutation from the high bits of a 64-bit LCG walk.
        h = h
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let a = 1 + reduce(high32(h), base.base - 1);
        let c = reduce(high32(h.wrapping_mul(0x9e37_79b9_7f4a_7c15)), base.base);
        let (_, permuted) = div_rem(a * digit + c, base);
        reversed = reversed * base.base as u64 + permuted as u64;
    }
    // reversed < b^K, so the product is < 2^32 and the cast floors.
    (reversed as f64 * base.inverse_power * 4_294_967_296.0) as u32
}

/// The film-scaled layout of the per-pixel enumeration: scales 2^j and 3^k and the CRT
/// coefficients. Computed once per sampler.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct PixelLayout {
    exponent2: u32,
    exponent3: u32,
    scale3: u64,
    stride: u64,
    /// `3^k · (3^k)^{-1} mod 2^j`, the CRT coefficient of the residue mod 2^j.
    coefficient2: u64,
    /// `2^j · (2^j)^{-1} mod 3^k`.
    coefficient3: u64,
}

/// Inverse of a modulo m (gcd(a, m) = 1), by the extended Euclidean algorithm; 0 when m = 1.
fn inverse_mod(a: u64, m: u64) -> u64 {
    let (mut old_r, mut r) = (a as i128 % m as i128, m as i128);
    let (mut old_s, mut s) = (1i128, 0i128);
    while r != 0 {
        let q = old_r / r;
        (old_r, r) = (r, old_r - q * r);
        (old_s, s) = (s, old_s - q * s);
    }
    old_s.rem_euclid(m as i128) as u64
}

impl PixelLayout {
    pub(crate) fn new(resolution: (u32, u32)) -> Self {
        let mut exponent2 = 0;
        while exponent2 < MAX_EXPONENT_2 && (1u64 << exponent2) < resolution.0 as u64 {
            exponent2 += 1;
        }
        let (mut exponent3, mut scale3) = (0, 1u64);
        while exponent3 < MAX_EXPONENT_3 && scale3 < resolution.1 as u64 {
            exponent3 += 1;
            scale3 *= 3;
        }
        let scale2 = 1u64 << exponent2;
        let stride = scale2 * scale3;
        PixelLayout {
            exponent2,
            exponent3,
            scale3,
            stride,
            coefficient2: scale3 * inverse_mod(scale3, scale2) % stride,
            coefficient3: scale2 * inverse_mod(scale2, scale3) % stride,
        }
    }

    /// The first global index of pixel (x, y): `i_p mod 2^j = rev_j(x)`, `i_p mod 3^k = rev3_k(y)`.
    fn pixel_offset(&self, x: u32, y: u32) -> u64 {
        let x = x as u64 & ((1u64 << self.exponent2) - 1);
        let y = y as u64 % self.scale3;
        let r2 = inverse_radical_inverse(2, x, self.exponent2).unwrap_or(0);
        let r3 = inverse_radical_inverse(3, y, self.exponent3).unwrap_or(0);
        ((r2 as u128 * self.coefficient2 as u128 + r3 as u128 * self.coefficient3 as u128)
            % self.stride as u128) as u64
    }
}

/// The stream of one pixel sample or light path: its global Halton index and the indices whose
/// radical inverses give the first two dimensions (in-pixel position for a pixel sample).
#[derive(Clone, Copy, Debug)]
pub(crate) struct HaltonStream {
    index: u64,
    index2: u64,
    index3: u64,
    key: u64,
}

impl HaltonStream {
    /// Sample `sample` of pixel (x, y).
    pub(crate) fn pixel(layout: &PixelLayout, x: u32, y: u32, sample: u32, key: u64) -> Self {
        let index = sample as u64 * layout.stride + layout.pixel_offset(x, y);
        HaltonStream {
            index,
            index2: index >> layout.exponent2,
            index3: index / layout.scale3,
            key,
        }
    }

    /// Point `index` of the global scrambled sequence.
    pub(crate) fn global(index: u64, key: u64) -> Self {
        HaltonStream {
            index,
            index2: index,
            index3: index,
            key,
        }
    }

    /// The global Halton index of the stream.
    #[cfg(test)]
    pub(crate) fn global_index(&self) -> u64 {
        self.index
    }

    #[inline]
    pub(crate) fn sample(&self, dimension: u32) -> f32 {
        let index = match dimension {
            0 => self.index2,
            1 => self.index3,
            _ => self.index,
        };
        let permutation_key = hash_dimension(self.key, dimension);
        let bits = match BASES.get(dimension as usize) {
            Some(base) => scrambled_fixed_point(base, index, permutation_key),
            None => high32(mix64(permutation_key ^ mix64(index))),
        };
        u32_to_unit_f32(bits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primes_are_the_first_primes() {
        assert_eq!(
            (0..10).map(|d| prime(d).unwrap_or(0)).collect::<Vec<_>>(),
            [2, 3, 5, 7, 11, 13, 17, 19, 23, 29]
        );
        assert_eq!(prime(HALTON_DIMENSIONS - 1), Some(8161)); // the 1024th prime
        assert_eq!(prime(HALTON_DIMENSIONS), None);
    }

    #[test]
    fn radical_inverse_reverses_digits() {
        assert_eq!(radical_inverse(2, 1), Some(0.5));
        assert_eq!(radical_inverse(2, 6), Some(0.375)); // 110₂ → 0.011₂
        let phi3_5 = radical_inverse(3, 5).unwrap_or(0.0); // 12₃ → 0.21₃ = 7/9
        assert!((phi3_5 - 7.0 / 9.0).abs() < 1e-15);
        let phi5_38 = radical_inverse(5, 38).unwrap_or(0.0); // 123₅ → 0.321₅ = 86/125
        assert!((phi5_38 - 86.0 / 125.0).abs() < 1e-15);
        assert_eq!(radical_inverse(1, 3), None);
        // 7 = 21₃ reversed is 12₃ = 5, and Φ_3(5)·3² = 7.
        assert_eq!(inverse_radical_inverse(3, 7, 2), Some(5));
    }
}
