//! The gather's two row loops in AVX2 intrinsics: a uniform VPL's row of contributions with
//! its luminance ([`uniform_row`]), and culling's decisions ([`decide`]).
//!
//! Each computes what its portable form in `super` computes, operation for operation, so the
//! results are bitwise the same (tests below, on rows with zeros, NaNs and infinities). Why
//! they exist: compiled from the portable loops, the AVX2 build packed each row's comparison
//! masks to 16 bits and back, ran culling's lane loop two lanes at a time (the tree of
//! `max8` guided the vectoriser), and gathered the live bits one shift per lane; here a mask
//! stays a 256-bit register from the comparison to the store, `movmskps` gives the bits, and
//! culling's running sums stay in registers (docs/performance.md, "Fifteenth round").
//!
//! The mapping of the portable code's float operations, each exact as IEEE says:
//! `a.max(b)` and `a.min(b)` with b a number → `maxps(a, b)`, `minps(a, b)` (the second operand
//! where a is a NaN, as Rust's `max`/`min` give b); `if a > b { a } else { b }` → `maxps(a, b)`;
//! `!(a <= 0)` → `cmp(a, 0, NLE_UQ)`; `a > 0` → `cmp(a, 0, GT_OQ)`; `x.is_finite()` →
//! `cmp(|x|, ∞, LT_OQ)`; `-x` → sign-bit XOR. Sums keep the portable code's order (Rust
//! never reassociates or fuses them).
#![allow(unsafe_code)]

use super::{Decided, LaneMask, ReceiverLanes, Roulette, Rows};
use crate::material::LUMINANCE_WEIGHTS;
use crate::vpl::UniformVpl;
use std::arch::x86_64::*;

/// Eight floats.
#[inline]
#[target_feature(enable = "avx2")]
fn load(a: &[f32; 8]) -> __m256 {
    // SAFETY: `a` is 8 initialised f32 = 32 bytes; the load has no alignment requirement.
    unsafe { _mm256_loadu_ps(a.as_ptr()) }
}

/// Stores eight floats.
#[inline]
#[target_feature(enable = "avx2")]
fn store(a: &mut [f32; 8], v: __m256) {
    // SAFETY: `a` is 8 writable f32 = 32 bytes; the store has no alignment requirement.
    unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) }
}

/// A [`LaneMask`] as a float mask.
#[inline]
#[target_feature(enable = "avx2")]
fn load_mask(a: &LaneMask) -> __m256 {
    // SAFETY: `a` is 8 initialised u32 = 32 bytes; the load has no alignment requirement.
    _mm256_castsi256_ps(unsafe { _mm256_loadu_si256(a.as_ptr().cast()) })
}

/// Stores a float mask as a [`LaneMask`].
#[inline]
#[target_feature(enable = "avx2")]
fn store_mask(a: &mut LaneMask, m: __m256) {
    // SAFETY: `a` is 8 writable u32 = 32 bytes; the store has no alignment requirement.
    unsafe { _mm256_storeu_si256(a.as_mut_ptr().cast(), _mm256_castps_si256(m)) }
}

/// d·v = (d_x v_x + d_y v_y) + d_z v_z, lane by lane, for a VPL-side `v` (the same in all lanes).
#[inline]
#[target_feature(enable = "avx2")]
fn dot_broadcast(d: [__m256; 3], v: glam::Vec3) -> __m256 {
    let term = |a: __m256, b: f32| _mm256_mul_ps(a, _mm256_set1_ps(b));
    _mm256_add_ps(
        _mm256_add_ps(term(d[0], v.x), term(d[1], v.y)),
        term(d[2], v.z),
    )
}

/// d·v for a receiver-side `v` (a lane each).
#[inline]
#[target_feature(enable = "avx2")]
fn dot_lanes(d: [__m256; 3], v: &[[f32; 8]; 3]) -> __m256 {
    let term = |a: __m256, b: &[f32; 8]| _mm256_mul_ps(a, load(b));
    _mm256_add_ps(
        _mm256_add_ps(term(d[0], &v[0]), term(d[1], &v[1])),
        term(d[2], &v[2]),
    )
}

/// [`super::uniform_contributions`] and then [`super::row_luminance`] of the row, into `live`,
/// `value` and `y`.
#[inline]
#[target_feature(enable = "avx2")]
pub(super) fn uniform_row(
    x: &UniformVpl,
    r: &ReceiverLanes,
    b: f32,
    live: &mut LaneMask,
    value: &mut [[f32; 8]; 3],
    y: &mut [f32; 8],
) {
    let zero = _mm256_setzero_ps();
    let nle = |a: __m256| _mm256_cmp_ps::<_CMP_NLE_UQ>(a, zero); // !(a <= 0)
    let gt = |a: __m256| _mm256_cmp_ps::<_CMP_GT_OQ>(a, zero); // a > 0
    let negate = |a: __m256| _mm256_xor_ps(a, _mm256_set1_ps(-0.0));
    let abs = |a: __m256| _mm256_andnot_ps(_mm256_set1_ps(-0.0), a);
    let d = [0, 1, 2].map(|k| _mm256_sub_ps(_mm256_set1_ps(x.p[k]), load(&r.p[k])));
    let d2 = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(d[0], d[0]), _mm256_mul_ps(d[1], d[1])),
        _mm256_mul_ps(d[2], d[2]),
    );
    let seen_side = nle(_mm256_mul_ps(dot_lanes(d, &r.ng), load(&r.side)));
    let dot_y = dot_lanes(d, &r.ns);
    let reflects = gt(_mm256_mul_ps(dot_y, load(&r.wo_z)));
    let dot_x = negate(dot_broadcast(d, x.n));
    let lit_side = if x.surface {
        let dot_xg = negate(dot_broadcast(d, x.ng));
        _mm256_and_ps(
            nle(_mm256_mul_ps(dot_xg, _mm256_set1_ps(x.arrived.0))),
            nle(_mm256_mul_ps(dot_x, _mm256_set1_ps(x.arrived.1))),
        )
    } else {
        nle(dot_x)
    };
    let inv = _mm256_div_ps(
        _mm256_set1_ps(1.0),
        _mm256_max_ps(d2, _mm256_set1_ps(f32::MIN_POSITIVE)),
    );
    let g = _mm256_min_ps(
        _mm256_mul_ps(
            _mm256_mul_ps(abs(dot_x), inv),
            _mm256_mul_ps(abs(dot_y), inv),
        ),
        _mm256_set1_ps(b),
    );
    let c = [0, 1, 2].map(|k| {
        _mm256_mul_ps(
            _mm256_mul_ps(_mm256_set1_ps(x.radiated[k]), load(&r.albedo[k])),
            g,
        )
    });
    // !finite = some channel's |c| is not below ∞ (a NaN or an infinity).
    let not_finite =
        |a: __m256| _mm256_cmp_ps::<_CMP_NLT_UQ>(abs(a), _mm256_set1_ps(f32::INFINITY));
    let infinite = _mm256_or_ps(
        _mm256_or_ps(not_finite(c[0]), not_finite(c[1])),
        not_finite(c[2]),
    );
    let max = _mm256_max_ps(c[0], _mm256_max_ps(c[1], c[2]));
    let contributes = _mm256_or_ps(infinite, gt(max));
    let exists = _mm256_and_ps(
        _mm256_and_ps(
            _mm256_and_ps(_mm256_and_ps(gt(d2), seen_side), lit_side),
            reflects,
        ),
        contributes,
    );
    let mask = _mm256_and_ps(load_mask(&r.active), exists);
    store_mask(live, mask);
    for (v, c) in value.iter_mut().zip(c) {
        store(v, c);
    }
    // luminance(c) = (w_r r + w_g g) + w_b b, 0 where not live.
    let w = LUMINANCE_WEIGHTS;
    let weigh = |c: __m256, w: f32| _mm256_mul_ps(c, _mm256_set1_ps(w));
    let lum = _mm256_add_ps(
        _mm256_add_ps(weigh(c[0], w.x), weigh(c[1], w.y)),
        weigh(c[2], w.z),
    );
    store(y, _mm256_and_ps(lum, mask));
}

/// The largest of eight floats, none of them a NaN (any order of maxima gives the same bits).
#[inline]
#[target_feature(enable = "avx2")]
fn max8(q: __m256) -> f32 {
    let h = _mm_max_ps(_mm256_castps256_ps128(q), _mm256_extractf128_ps::<1>(q));
    let h = _mm_max_ps(h, _mm_movehl_ps(h, h));
    _mm_cvtss_f32(_mm_max_ss(h, _mm_shuffle_ps::<1>(h, h)))
}

/// [`super::decide`], bitwise.
#[inline]
#[target_feature(enable = "avx2")]
pub(super) fn decide(rows: Rows<'_>, mut roulette: Roulette<'_>, inverse: &[f32; 8]) -> Decided {
    let zero = _mm256_setzero_ps();
    let inverse = load(inverse);
    let mut weak_sum = [zero; 3];
    let mut largest = [zero; 3];
    for (j, live, value, y) in rows.each() {
        let mask = load_mask(live);
        let live_bits = _mm256_movemask_ps(mask) as u8;
        if live_bits == 0 {
            continue;
        }
        let y = load(y);
        let weak = _mm256_blendv_ps(
            _mm256_set1_ps(f32::INFINITY),
            _mm256_mul_ps(y, inverse),
            _mm256_cmp_ps::<_CMP_GT_OQ>(y, zero),
        );
        let p = max8(_mm256_and_ps(weak, mask));
        if !(p < 1.0) {
            roulette.strong(j, live_bits);
            continue;
        }
        let scale = 1.0 / p;
        let scale_v = _mm256_set1_ps(scale);
        for k in 0..3 {
            let c = _mm256_and_ps(load(&value[k]), mask);
            weak_sum[k] = _mm256_add_ps(weak_sum[k], c);
            largest[k] = _mm256_max_ps(_mm256_mul_ps(c, scale_v), largest[k]);
        }
        if roulette.weak(j, live_bits, p) {
            for channel in value.iter_mut() {
                store(channel, _mm256_mul_ps(load(channel), scale_v));
            }
        } else {
            *live = [0; 8];
        }
    }
    let unpack = |v: [__m256; 3]| {
        v.map(|v| {
            let mut a = [0.0f32; 8];
            store(&mut a, v);
            a
        })
    };
    roulette.decided(unpack(weak_sum), unpack(largest))
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::{decide as portable_decide, mask_of, row_luminance, uniform_contributions};
    use super::*;
    use glam::Vec3;

    /// A small deterministic generator of awkward floats: mostly ordinary values of both signs,
    /// with zeros (both signs), NaNs, infinities and tiny values mixed in.
    pub(in super::super) struct Floats(pub u64);

    impl Floats {
        fn next(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = (self.0 >> 33) as u32;
            match r % 16 {
                0 => 0.0,
                1 => -0.0,
                2 => f32::NAN,
                3 => f32::INFINITY,
                4 => f32::MIN_POSITIVE * (r % 7) as f32,
                _ => ((r >> 4) as f32 / (1u32 << 27) as f32 - 0.5) * 4.0,
            }
        }
        fn tame(&mut self) -> f32 {
            let v = self.next();
            if v.is_finite() {
                v
            } else {
                0.5
            }
        }
        fn vec3(&mut self) -> Vec3 {
            Vec3::new(self.tame(), self.tame(), self.tame())
        }
        fn lanes(&mut self) -> [f32; 8] {
            std::array::from_fn(|_| self.next())
        }
        /// 8 receivers of awkward values, some lanes inactive.
        pub(in super::super) fn receivers(&mut self) -> ReceiverLanes {
            let mut r = ReceiverLanes::default();
            for l in 0..8 {
                let (p, ng, ns, albedo) =
                    (self.vec3(), self.vec3(), self.vec3(), self.vec3().abs());
                let (side, wo_z) = (self.next(), self.next());
                r.set(l, p, ng, ns, side, wo_z, albedo);
                if self.next() > 1.0 {
                    r.active[l] = 0;
                }
            }
            r
        }
        /// A uniform VPL for test `case`: in some cases exactly at a receiver, very bright, or
        /// an area emitter.
        pub(in super::super) fn uniform_vpl(
            &mut self,
            case: usize,
            r: &ReceiverLanes,
        ) -> UniformVpl {
            UniformVpl {
                p: if case % 7 == 0 {
                    Vec3::from_array([r.p[0][0], r.p[1][0], r.p[2][0]])
                } else {
                    self.vec3() * 3.0
                },
                n: self.vec3(),
                ng: self.vec3(),
                radiated: self.vec3().abs() * if case % 11 == 0 { 1e38 } else { 1.0 },
                arrived: (self.next(), self.next()),
                surface: case % 3 != 0,
            }
        }
    }

    /// The bits of each float, every NaN as one value: which NaN an operation returns
    /// depends on its operand order, which the compiler may swap in a commutative product; a
    /// NaN term is counted as invalid whatever its payload.
    pub(in super::super) fn bits<const N: usize>(a: [f32; N]) -> [u32; N] {
        a.map(|v| if v.is_nan() { u32::MAX } else { v.to_bits() })
    }

    #[test]
    fn uniform_row_is_bitwise_the_portable_row() {
        if !crate::simd::avx2_fma() {
            return; // nothing to compare on this CPU
        }
        let mut f = Floats(7);
        for case in 0..20_000 {
            let r = f.receivers();
            // Some rows with receivers exactly at the VPL or on its plane.
            let x = f.uniform_vpl(case, &r);
            let b = [1e-4, 1.0, 30.0, f32::INFINITY][case % 4];
            let (mut live, mut value) = ([0u32; 8], [[0.0f32; 8]; 3]);
            uniform_contributions(&x, &r, b, &mut live, &mut value);
            let y = row_luminance(&live, &value);
            let (mut live2, mut value2, mut y2) = ([0u32; 8], [[0.0f32; 8]; 3], [0.0f32; 8]);
            // SAFETY: the CPU has AVX2 (checked above).
            unsafe { uniform_row(&x, &r, b, &mut live2, &mut value2, &mut y2) };
            assert_eq!(live, live2, "case {case}: live lanes");
            assert_eq!(value.map(bits), value2.map(bits), "case {case}: values");
            assert_eq!(bits(y), bits(y2), "case {case}: luminance");
        }
    }

    #[test]
    fn decisions_are_bitwise_the_portable_ones() {
        if !crate::simd::avx2_fma() {
            return;
        }
        let mut f = Floats(11);
        for case in 0..2_000 {
            let n = 1 + case % 60;
            let live: Vec<LaneMask> = (0..n)
                .map(|_| std::array::from_fn(|_| mask_of(f.next() > 0.0)))
                .collect();
            let value: Vec<[[f32; 8]; 3]> = (0..n)
                .map(|_| [0; 3].map(|_| f.lanes().map(|v| v.abs() * 0.1)))
                .collect();
            let luminance: Vec<[f32; 8]> = live
                .iter()
                .zip(&value)
                .map(|(m, v)| row_luminance(m, v))
                .collect();
            let inverse: [f32; 8] = std::array::from_fn(|_| f.next().abs() * 10.0);
            let u = (case as f32 + 0.5) / 2_000.0;
            let run = |avx2: bool| {
                let (mut live, mut value) = (live.clone(), value.clone());
                let mut traced = vec![(0, 0, false); n];
                let rows = Rows {
                    live: &mut live,
                    value: &mut value,
                    luminance: &luminance,
                };
                let roulette = Roulette::new(&mut traced, u);
                let d = if avx2 {
                    // SAFETY: the CPU has AVX2 (checked above).
                    unsafe { decide(rows, roulette, &inverse) }
                } else {
                    portable_decide(rows, roulette, &inverse)
                };
                traced.truncate(d.traced);
                let value: Vec<_> = value.iter().map(|v| v.map(bits)).collect();
                (
                    live,
                    value,
                    traced,
                    d.weak_sum.map(bits),
                    d.largest.map(bits),
                    d.cumulative.to_bits(),
                )
            };
            assert_eq!(run(false), run(true), "case {case}");
        }
    }
}
