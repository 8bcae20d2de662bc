//! Runtime CPU-feature dispatch: hot code compiled a second time for AVX2 + FMA (x86-64-v3's
//! vector and bit-manipulation instructions) and chosen at run time, so the binary stays built
//! for baseline x86-64 and never needs a newer CPU than the one it runs on.
//!
//! [`with_avx2_fma`] runs a closure through a `#[target_feature(enable = "avx2,fma,…")]`
//! trampoline when the CPU has those features (std caches the CPUID answer), and directly
//! otherwise. Everything the compiler inlines into the closure is compiled for the wider
//! instruction set: VEX three-operand encodings, BMI shifts and bit scans, 256-bit moves. Code it
//! does not inline (Embree, out-of-line helpers) runs as it always does.
//!
//! Images do not depend on the choice: Rust never contracts `a·b + c` into a fused multiply-add
//! on its own (only an explicit `mul_add` does, and the hot code has none), and every other
//! instruction gives the IEEE result, so both versions compute bitwise the same values (tested
//! by rendering both integrators with and without it, `tests/cli.rs`; see `RADIANT_NO_AVX2`
//! below).
//!
//! `RADIANT_NO_AVX2=1` in the environment forces the baseline version (read once): for
//! comparing the two, and as a way out should a CPU misreport its features.
//! `RADIANT_NO_AVX512=1` keeps the AVX2 version but turns off the AVX-512 forms ([`avx512`]):
//! the gather's pairs of uniform rows, its rows of Phong lobes compiled for AVX-512 by
//! [`with_avx512_if`] (their f64 cosines and powers 8 lanes per instruction, not 4), and the
//! path tracer's wavefront compiled for AVX-512 the same way (its diffuse lanes 16 per
//! instruction, its bounce blocks' seeds by 64-bit multiplies); all bitwise the same as the AVX2
//! forms.
//!
//! This module holds one of the crate's `unsafe` blocks outside [`crate::embree`]: the call into
//! the trampoline, whose precondition (the CPU has the features) is checked right before it. The
//! others are [`crate::geometry::offset_ray_origin`]'s SSE2 lanes (baseline x86-64), the Sobol'
//! stream's prefetch of its table lines (SSE, baseline x86-64; a hint that reads nothing), the AVX2
//! form of a bounce block's Sobol' values (`sampling::sobol::avx2`, entered through
//! [`crate::sampling::SampleStream::block8`] after the same check, and its AVX-512 seeds through
//! `SampleStream::block8_wide` after [`avx512`]), and the gather's row and
//! culling loops in AVX2 (`integrator::gather::avx2`, entered from `gather::uniform_row` and
//! `ContributionTable::cull` after the same check), its pairs of rows in AVX-512
//! (`integrator::gather::avx512`, entered from `gather::uniform_row_pairs` after [`avx512`]), and
//! the call into [`with_avx512_if`]'s trampoline, after [`avx512`].
#![allow(unsafe_code)]

use std::sync::OnceLock;

/// Whether the CPU runs AVX2, FMA, BMI1/2 and LZCNT code, and the baseline is not forced.
pub fn avx2_fma() -> bool {
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE.get_or_init(|| {
        let forced_off = std::env::var_os("RADIANT_NO_AVX2").is_some_and(|v| v != "0");
        !forced_off && detected()
    })
}

/// Whether the CPU also runs AVX-512F, DQ, VL and BW (the gather's 16-lane rows,
/// `integrator::gather::avx512`, and [`with_avx512_if`]), and neither `RADIANT_NO_AVX512` nor
/// `RADIANT_NO_AVX2` forces a narrower version. The rest of the AVX2 code stays as it is: only
/// functions built for AVX-512 use it.
pub fn avx512() -> bool {
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE.get_or_init(|| {
        let forced_off = std::env::var_os("RADIANT_NO_AVX512").is_some_and(|v| v != "0");
        !forced_off && avx2_fma() && detected_avx512()
    })
}

#[cfg(target_arch = "x86_64")]
fn detected_avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512dq")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx512bw")
}

#[cfg(not(target_arch = "x86_64"))]
fn detected_avx512() -> bool {
    false
}

#[cfg(target_arch = "x86_64")]
fn detected() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
}

#[cfg(not(target_arch = "x86_64"))]
fn detected() -> bool {
    false
}

/// `f()`, compiled for AVX2 + FMA where the CPU has them (see the module doc). Mark the closure
/// `#[inline(always)]` (otherwise it stays one out-of-line baseline function that both branches
/// call) and its callees `#[inline]`, for them to be compiled that way too.
#[inline(always)]
pub fn with_avx2_fma<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if avx2_fma() {
        // SAFETY: the only precondition of a `target_feature` function is that the CPU has the
        // features, and `avx2_fma` has just checked each of them with CPUID.
        return unsafe { avx2_fma_trampoline(f) };
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt")]
unsafe fn avx2_fma_trampoline<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// `f()`, compiled for AVX-512 as well if `wide` and the CPU has it ([`avx512`]), else as the
/// caller is compiled (call it from code already inside [`with_avx2_fma`]).
#[inline(always)]
pub fn with_avx512_if<R>(wide: bool, f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if wide && avx512() {
        // SAFETY: `avx512` has checked every feature of the trampoline with CPUID.
        return unsafe { avx512_trampoline(f) };
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,avx512f,avx512dq,avx512vl,avx512bw")]
unsafe fn avx512_trampoline<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_versions_give_the_same_result() {
        let work = || (1..2000u32).fold(0.0f32, |a, i| a * 0.999 + (i as f32).sqrt() / 3.0);
        assert_eq!(with_avx2_fma(work).to_bits(), work().to_bits());
    }
}
