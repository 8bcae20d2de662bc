//! Two uniform VPLs' rows at once in AVX-512 ([`uniform_row_pairs`]): the lower eight lanes of
//! each 512-bit register the first VPL against the gather's 8 receivers, the upper eight the
//! second against the same receivers. The loop over the pairs is inside the AVX-512 function,
//! so the AVX2 gather calls it once per gather (a function built for more features is not
//! inlined into one built for fewer: called per pair, it took longer than the AVX2 rows).
//!
//! Why: with 48 light paths per camera sample a gather has about twice the 53 rows it had with 24,
//! and the uniform row was the largest single share of `ir`'s time in perf, 17 %
//! (docs/performance.md, "Seventeenth round"). Each lane runs the operations of
//! [`super::avx2::uniform_row`] in the same order, so both rows are bitwise what two calls of it
//! (and so of the portable [`super::uniform_contributions`]) give (test below). The mapping of the
//! float operations is that module's; a comparison gives a 16-bit mask, which is turned into words
//! only to store the rows' [`LaneMask`]s.
#![allow(unsafe_code)]

use super::{LaneMask, ReceiverLanes};
use crate::material::LUMINANCE_WEIGHTS;
use crate::vpl::UniformVpl;
use std::arch::x86_64::*;

/// The upper eight lanes: the second VPL's.
const SECOND: __mmask16 = 0xff00;

/// A receiver field, the same eight lanes in both halves.
#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
fn lanes(a: &[f32; 8]) -> __m512 {
    // SAFETY: `a` is 8 initialised f32 = 32 bytes; the load has no alignment requirement.
    _mm512_broadcast_f32x8(unsafe { _mm256_loadu_ps(a.as_ptr()) })
}

/// The receivers' fields, each in both halves: loaded once per gather, for all its row pairs.
struct Receivers {
    p: [__m512; 3],
    ng: [__m512; 3],
    ns: [__m512; 3],
    side: __m512,
    wo_z: __m512,
    albedo: [__m512; 3],
    active: __m512i,
}

impl Receivers {
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    fn of(r: &ReceiverLanes) -> Self {
        Receivers {
            p: [0, 1, 2].map(|k| lanes(&r.p[k])),
            ng: [0, 1, 2].map(|k| lanes(&r.ng[k])),
            ns: [0, 1, 2].map(|k| lanes(&r.ns[k])),
            side: lanes(&r.side),
            wo_z: lanes(&r.wo_z),
            albedo: [0, 1, 2].map(|k| lanes(&r.albedo[k])),
            // SAFETY: `r.active` is 8 initialised u32 = 32 bytes; no alignment requirement.
            active: _mm512_broadcast_i32x8(unsafe { _mm256_loadu_si256(r.active.as_ptr().cast()) }),
        }
    }
}

/// The rows of `x[0]`, `x[1]`, … two at a time, as long as both VPLs of the next pair are
/// uniform and the three row slices hold it: row j's live lanes, values and luminance into
/// `live[j]`, `value[j]` and `y[j]`. Returns the number of rows written (even); the caller
/// computes the rest with the AVX2 rows.
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn uniform_row_pairs(
    x: &[Option<UniformVpl>],
    r: &ReceiverLanes,
    b: f32,
    live: &mut [LaneMask],
    value: &mut [[[f32; 8]; 3]],
    y: &mut [[f32; 8]],
) -> usize {
    let r = Receivers::of(r);
    let mut j = 0;
    while let (Some(Some(x0)), Some(Some(x1))) = (x.get(j), x.get(j + 1)) {
        let (Some((live, _)), Some((value, _)), Some((y, _))) = (
            live.get_mut(j..)
                .and_then(|s| s.split_first_chunk_mut::<2>()),
            value
                .get_mut(j..)
                .and_then(|s| s.split_first_chunk_mut::<2>()),
            y.get_mut(j..).and_then(|s| s.split_first_chunk_mut::<2>()),
        ) else {
            break;
        };
        uniform_row_pair([x0, x1], &r, b, live, value, y);
        j += 2;
    }
    j
}

/// [`super::avx2::uniform_row`] of `x[0]` into `live[0]`, `value[0]`, `y[0]` and of `x[1]`
/// into `live[1]`, `value[1]`, `y[1]`, both at the receivers `r`, bound `b`.
#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
fn uniform_row_pair(
    x: [&UniformVpl; 2],
    r: &Receivers,
    b: f32,
    live: &mut [LaneMask; 2],
    value: &mut [[[f32; 8]; 3]; 2],
    y: &mut [[f32; 8]; 2],
) {
    // The VPLs' 14 floats (p, n, ng, radiated, arrived: `UniformVpl` is `repr(C)`, its offsets
    // asserted beside it), one vector each; field k of both is then one permute, the first
    // VPL's value in the lower half and the second's in the upper. The mask keeps the load
    // inside the struct.
    // SAFETY: each reference points to a whole `UniformVpl`, whose first 56 bytes are those
    // floats; masked-off lanes are not read.
    let v = x.map(|x| unsafe { _mm512_maskz_loadu_ps(0x3fff, (x as *const UniformVpl).cast()) });
    let field = |k: i32| {
        let index =
            _mm512_mask_blend_epi32(SECOND, _mm512_set1_epi32(k), _mm512_set1_epi32(16 + k));
        _mm512_permutex2var_ps(v[0], index, v[1])
    };
    let vec3 = |k: i32| [field(k), field(k + 1), field(k + 2)];
    let (xp, xn, xng, radiated) = (vec3(0), vec3(3), vec3(6), vec3(9));
    let (arrived_g, arrived_s) = (field(12), field(13));
    let zero = _mm512_setzero_ps();
    let nle = |a: __m512| _mm512_cmp_ps_mask::<_CMP_NLE_UQ>(a, zero); // !(a <= 0)
    let gt = |a: __m512| _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a, zero); // a > 0
    let negate = |a: __m512| _mm512_xor_ps(a, _mm512_set1_ps(-0.0));
    let abs = |a: __m512| _mm512_andnot_ps(_mm512_set1_ps(-0.0), a);
    // (d_x v_x + d_y v_y) + d_z v_z
    let dot = |d: &[__m512; 3], v: &[__m512; 3]| {
        _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(d[0], v[0]), _mm512_mul_ps(d[1], v[1])),
            _mm512_mul_ps(d[2], v[2]),
        )
    };
    let d = [0, 1, 2].map(|k| _mm512_sub_ps(xp[k], r.p[k]));
    let d2 = dot(&d, &d);
    let seen_side = nle(_mm512_mul_ps(dot(&d, &r.ng), r.side));
    let dot_y = dot(&d, &r.ns);
    let reflects = gt(_mm512_mul_ps(dot_y, r.wo_z));
    let dot_x = negate(dot(&d, &xn));
    // A surface VPL lights the side its light arrived on, an emitter its front: both tests for
    // both halves, each half taking its VPL's.
    let dot_xg = negate(dot(&d, &xng));
    let arrived = nle(_mm512_mul_ps(dot_xg, arrived_g)) & nle(_mm512_mul_ps(dot_x, arrived_s));
    let front = nle(dot_x);
    let surface = if x[0].surface { !SECOND } else { 0 } | if x[1].surface { SECOND } else { 0 };
    let lit_side = (surface & arrived) | (!surface & front);
    let inv = _mm512_div_ps(
        _mm512_set1_ps(1.0),
        _mm512_max_ps(d2, _mm512_set1_ps(f32::MIN_POSITIVE)),
    );
    let g = _mm512_min_ps(
        _mm512_mul_ps(
            _mm512_mul_ps(abs(dot_x), inv),
            _mm512_mul_ps(abs(dot_y), inv),
        ),
        _mm512_set1_ps(b),
    );
    let c = [0, 1, 2].map(|k| _mm512_mul_ps(_mm512_mul_ps(radiated[k], r.albedo[k]), g));
    // !finite = some channel's |c| is not below ∞ (a NaN or an infinity).
    let not_finite =
        |a: __m512| _mm512_cmp_ps_mask::<_CMP_NLT_UQ>(abs(a), _mm512_set1_ps(f32::INFINITY));
    let infinite = not_finite(c[0]) | not_finite(c[1]) | not_finite(c[2]);
    let max = _mm512_max_ps(c[0], _mm512_max_ps(c[1], c[2]));
    let contributes = infinite | gt(max);
    let exists = gt(d2) & seen_side & lit_side & reflects & contributes;
    // The receiver's active word is all ones or 0, so the live words are those of `exists`
    // where it is active.
    let words = _mm512_maskz_mov_epi32(exists, r.active);
    // SAFETY: `live` is 2 × 8 writable u32 = 64 bytes; the store has no alignment requirement.
    unsafe { _mm512_storeu_si512(live.as_mut_ptr().cast(), words) };
    let [first, second] = value;
    for k in 0..3 {
        // SAFETY: each is 8 writable f32 = 32 bytes; no alignment requirement.
        unsafe {
            _mm256_storeu_ps(first[k].as_mut_ptr(), _mm512_castps512_ps256(c[k]));
            _mm256_storeu_ps(second[k].as_mut_ptr(), _mm512_extractf32x8_ps::<1>(c[k]));
        }
    }
    // luminance(c) = (w_r r + w_g g) + w_b b, 0 where not live.
    let w = LUMINANCE_WEIGHTS;
    let weigh = |c: __m512, w: f32| _mm512_mul_ps(c, _mm512_set1_ps(w));
    let lum = _mm512_add_ps(
        _mm512_add_ps(weigh(c[0], w.x), weigh(c[1], w.y)),
        weigh(c[2], w.z),
    );
    let lum = _mm512_and_ps(lum, _mm512_castsi512_ps(words));
    // SAFETY: `y` is 2 × 8 writable f32 = 64 bytes; the store has no alignment requirement.
    unsafe { _mm512_storeu_ps(y.as_mut_ptr().cast(), lum) };
}

#[cfg(test)]
mod tests {
    use super::super::avx2::tests::{bits, Floats};
    use super::super::{row_luminance, uniform_contributions};
    use super::*;

    #[test]
    fn pairs_of_rows_are_bitwise_the_portable_rows() {
        if !crate::simd::avx512() {
            eprintln!(
                "the CPU has no AVX-512F/DQ (or RADIANT_NO_AVX512 is set): nothing to compare"
            );
            return;
        }
        let mut f = Floats(11);
        for case in 0..5_000 {
            let r = f.receivers();
            // Runs of uniform VPLs broken by a non-uniform one: pairs while both are uniform.
            let x: Vec<Option<UniformVpl>> = (0..7)
                .map(|i| (i != 3 || case % 2 == 0).then(|| f.uniform_vpl(case * 7 + i, &r)))
                .collect();
            let b = [1e-4, 1.0, 30.0, f32::INFINITY][case % 4];
            let n = x.len();
            let (mut live, mut value, mut y) = (
                vec![[7u32; 8]; n],
                vec![[[7.0f32; 8]; 3]; n],
                vec![[7.0f32; 8]; n],
            );
            // SAFETY: the CPU has AVX-512F and DQ (checked above).
            let done = unsafe { uniform_row_pairs(&x, &r, b, &mut live, &mut value, &mut y) };
            assert_eq!(
                done,
                if case % 2 == 0 { 6 } else { 2 },
                "case {case}: rows written"
            );
            for j in 0..n {
                if j >= done {
                    assert_eq!(
                        (live[j], y[j]),
                        ([7; 8], [7.0; 8]),
                        "case {case}: row {j} untouched"
                    );
                    continue;
                }
                let Some(xj) = &x[j] else {
                    unreachable!("row {j} was written")
                };
                let (mut l, mut v) = ([0u32; 8], [[0.0f32; 8]; 3]);
                uniform_contributions(xj, &r, b, &mut l, &mut v);
                assert_eq!(l, live[j], "case {case}, row {j}: live lanes");
                assert_eq!(
                    v.map(bits),
                    value[j].map(bits),
                    "case {case}, row {j}: values"
                );
                assert_eq!(
                    bits(row_luminance(&l, &v)),
                    bits(y[j]),
                    "case {case}, row {j}: luminance"
                );
            }
        }
    }
}
