//! Glossy reflection: Lambertian plus the energy-conserving normalised modified Phong lobe
//! (Lafortune & Willems 1994, "Using the modified Phong reflectance model for physically based
//! rendering"):
//!
//! `f_s(wo, wi) = Kd/π + Ks·(n+2)/(2π)·cos^n α`, `cos α = max(wi · R(wo), 0)`, `R(wo) = (−x, −y, z)`.
//!
//! The factor (n+2)/(2π) makes the lobe's directional albedo exactly Ks at normal incidence
//! (`∫ cos^n α cos θ dω = 2π/(n+2)` when R(wo) = n) and smaller elsewhere, so Kd + Ks ≤ 1 conserves
//! energy. The lobe is symmetric in wo and wi (`wi·R(wo) = wo·R(wi)`): reciprocal, so radiance and
//! importance transport share it.
//!
//! Sampling: pick the lobe with probability proportional to the luminance of Kd and Ks, then
//! cosine-hemisphere or `cos^n α` around R(wo) with density `(n+1)/(2π) cos^n α`. Phong
//! directions below the surface are returned as `None`; `pdf` is the mixture density over the
//! directions `sample` can return, so it integrates to less than one by exactly the probability of
//! `None`. Two-sided: a configuration below the surface is mirrored onto the upper side.
//!
//! Numerics for stiff lobes (Ns up to 1e4 and beyond): the sampler forms `sin² α = −expm1(2 ln u /
//! (n+1))` instead of `1 − cos² α` (which cancels catastrophically when cos α ≈ 1 − 1e-5), and the
//! evaluation forms `cos^n α` in f64 from renormalised directions: a direction of length 1 + 1e-7
//! (ordinary f32 rounding) would otherwise scale the lobe by (1 + 1e-7)^n, 1e-3 at n = 1e4, which
//! the chi-square test detected as a 1.5e-4 error in the lobe's total probability.

use super::{luminance, reflect_local, reflection_configuration, BsdfSample};
use crate::geometry::Frame;
use crate::sampling::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// Lambertian + normalised modified Phong.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Glossy {
    /// Diffuse albedo `Kd`.
    pub kd: Vec3,
    /// Specular albedo `Ks` (the Phong lobe's albedo at normal incidence).
    pub ks: Vec3,
    /// Phong exponent `n` (`Ns`), ≥ 0.
    pub exponent: f32,
    /// Probability of sampling the diffuse lobe: `lum(Kd)/(lum(Kd) + lum(Ks))`.
    diffuse_probability: f32,
}

impl Glossy {
    /// Glossy BSDF. The caller guarantees Kd, Ks ≥ 0 with Kd + Ks ≤ 1 and a finite `exponent` ≥ 0
    /// ([`super::Material::from_params`] validates MTL input).
    pub fn new(kd: Vec3, ks: Vec3, exponent: f32) -> Self {
        let (d, s) = (luminance(kd), luminance(ks));
        let diffuse_probability = if d + s > 0.0 { d / (d + s) } else { 0.5 };
        Glossy {
            kd,
            ks,
            exponent: exponent.max(0.0),
            diffuse_probability,
        }
    }

    /// Probability that [`Glossy::sample`] picks the diffuse lobe, `P_d`.
    pub fn diffuse_probability(&self) -> f32 {
        self.diffuse_probability
    }

    /// `cos^n α` with `cos α = ŵi·R(ŵo)`, in f64 for renormalised directions (see module doc):
    /// `cos α = (wi·R(wo)) / √(|wi|²|R(wo)|²)`, one root and one division (normalising each
    /// direction took two of each, and their latency was most of the lobe's cost), 0 beyond 90°.
    #[inline]
    fn phong_cosine_power(&self, wo: Vec3, wi: Vec3) -> f64 {
        let (r, wi) = (reflect_local(wo).as_dvec3(), wi.as_dvec3());
        let dot = r.dot(wi);
        // (Also 0 for a zero-length or NaN direction.)
        if !(dot > 0.0) {
            return 0.0;
        }
        let cos_alpha = (dot / (r.length_squared() * wi.length_squared()).sqrt()).min(1.0);
        power(cos_alpha, self.exponent)
    }

    /// `Kd/π + Ks·(n+2)/(2π)·cos^n α` on the side of `wo`, 0 across the surface.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        let Some((wo, wi)) = reflection_configuration(wo, wi) else {
            return Vec3::ZERO;
        };
        let lobe = self.lobe_scale() * self.phong_cosine_power(wo, wi);
        self.kd * FRAC_1_PI + self.ks * lobe as f32
    }

    /// (n+2)/(2π), the lobe's normalisation in [`Glossy::eval`], in f64.
    #[inline]
    pub(crate) fn lobe_scale(&self) -> f64 {
        (self.exponent as f64 + 2.0) / (2.0 * std::f64::consts::PI)
    }

    /// n as ⌊n⌋ and n − ⌊n⌋ (see [`split_exponent`]): the form in which the gather's lanes
    /// tell an integer n, which they square as [`Glossy::eval`] does, from another.
    #[inline]
    pub(crate) fn split_exponent(&self) -> Option<(u32, f64)> {
        split_exponent(self.exponent)
    }

    /// Mixture density `P_d·cos θi/π + (1 − P_d)·(n+1)/(2π)·cos^n α` on the side of `wo`, 0
    /// across the surface (where `sample` returns `None`).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let Some((wo, wi)) = reflection_configuration(wo, wi) else {
            return 0.0;
        };
        let n = self.exponent as f64;
        let lobe = (n + 1.0) / (2.0 * std::f64::consts::PI) * self.phong_cosine_power(wo, wi);
        let p_d = self.diffuse_probability;
        p_d * square_to_cosine_hemisphere_pdf(wi) + (1.0 - p_d) * lobe as f32
    }

    /// `wi` from the lobe `u_lobe` picks; weight `f·|cos θi|/pdf` with the mixture pdf. Always
    /// inlined, as [`super::Bsdf::sample`] is: out of line it ran its baseline x86-64 build
    /// (3.2 % of `path`'s time on a glossy box in perf, docs/performance.md "Nineteenth round").
    #[inline(always)]
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        let side = wo.z.signum();
        let wo_up = Vec3::new(wo.x, wo.y, wo.z.abs());
        let wi_up = if u_lobe < self.diffuse_probability {
            square_to_cosine_hemisphere(u)
        } else {
            self.sample_phong_lobe(wo_up, u)
        };
        if wi_up.z.is_nan() || wi_up.z <= 0.0 {
            return None;
        }
        let wi = Vec3::new(wi_up.x, wi_up.y, side * wi_up.z);
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let weight = self.eval(wo, wi) * wi_up.z / pdf;
        Some(BsdfSample {
            wi,
            weight,
            pdf,
            delta: false,
        })
    }

    /// Direction with density `(n+1)/(2π) cos^n α` around `R(wo)` (over the whole sphere of
    /// directions with α < 90°): `cos α = u^(1/(n+1))`, φ = 2π u₂. Formed as
    /// `r + (r (cos α − 1) + sin α (s cos φ + t sin φ))` with `cos α − 1 = expm1(ln u/(n+1))`, so
    /// the only rounding of the narrow lobe's offset from r is the final one: f32 cannot hold
    /// `cos α` near 1 to better than 6e-8, which is 1e-3 of `1 − cos α` at n = 1e4.
    pub(super) fn sample_phong_lobe(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let log_u = u.x.max(f32::MIN_POSITIVE).ln() / (self.exponent + 1.0);
        let cos_alpha_minus_one = log_u.exp_m1();
        let sin_alpha = (-(2.0 * log_u).exp_m1()).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        let frame = Frame::from_normal(reflect_local(wo).normalize());
        let offset =
            frame.n * cos_alpha_minus_one + (frame.s * phi.cos() + frame.t * phi.sin()) * sin_alpha;
        frame.n + offset
    }
}

/// Exponents up to this are raised by [`power`] without `powf` (at most 21 squarings): above
/// the loaders' [`super::MAX_PHONG_EXPONENT`].
const SQUARING_EXPONENTS: f32 = (1 << 20) as f32;

/// `x^n` for x in (0, 1] and a Phong exponent n ≥ 0: for an integer n up to
/// [`SQUARING_EXPONENTS`] (MTL's `Ns` mostly is one) by repeated squaring, else `powf`.
///
/// Why: the glossy lobe is evaluated for every VPL at every glossy receiver, and `powf` was 11 %
/// of `ir`'s time on `scenes/cornell-glossy` (perf, docs/performance.md "Eighteenth round").
/// The squarings are plain f64 products in a fixed order, so every build gives the same bits,
/// and so do the gather's lanes, which square in the same steps
/// (`integrator::gather::lobe_contributions`; `f64::powi` promises no precision and may differ
/// between builds). Each product rounds once, and a rounding error in a factor raised to 2^k
/// grows 2^k-fold, so the relative error is at most about 2n·2⁻⁵³: 2e-12 at n = 1e4, far below
/// f32's 6e-8 (the test below compares with `powf`). For a non-integer n (glTF's
/// Ns = 2/α² − 2 almost never is an integer) one `powf` is the fastest scalar form:
/// [`power_by_logarithm`], which the lanes use for a non-integer n, took a render of `path`
/// 1.02 → 1.21 s (its polynomials' latency, when they were summed by Horner's rule).
#[inline]
fn power(x: f64, n: f32) -> f64 {
    let mut bits = match split_exponent(n) {
        Some((whole, fraction)) if fraction == 0.0 => whole,
        _ => return x.powf(n as f64),
    };
    let (mut base, mut product) = (x, 1.0f64);
    while bits != 0 {
        if bits & 1 == 1 {
            product *= base;
        }
        base *= base;
        bits >>= 1;
    }
    product
}

/// n as ⌊n⌋ and n − ⌊n⌋ (exact in f32), up to [`SQUARING_EXPONENTS`]: where [`power`] squares
/// (a fraction of 0) and the gather's lanes raise to n without `powf`.
#[inline]
pub(crate) fn split_exponent(n: f32) -> Option<(u32, f64)> {
    (0.0..=SQUARING_EXPONENTS).contains(&n).then(|| {
        let whole = n.floor();
        (whole as u32, f64::from(n - whole))
    })
}

/// 1/k! for k = 0 … 10: e^u to degree 10, below 3e-13 relative for |u| ≤ ln 2 / 2.
const EXP_TAYLOR: [f64; 11] = {
    let mut c = [1.0f64; 11];
    let mut k = 1;
    while k < 11 {
        c[k] = c[k - 1] / k as f64;
        k += 1;
    }
    c
};

/// 1/(2k + 1) for k = 0 … 9: atanh(s)/s to s¹⁸, the next term below 3e-17 of it for
/// |s| ≤ 0.172, so that n log₂ x stays accurate for exponents n up to 2²⁰ (the test below).
const ATANH_SERIES: [f64; 10] = {
    let mut c = [1.0f64; 10];
    let mut k = 1;
    while k < 10 {
        c[k] = 1.0 / (2 * k + 1) as f64;
        k += 1;
    }
    c
};

/// 2⁵², whose f64 holds an integer below 2⁵² in its low mantissa bits.
const TWO_52: f64 = (1u64 << 52) as f64;

/// Σ_k c_k z^k by Estrin's scheme: pairs c_{2i} + c_{2i+1} z, then pairs of pairs with z², …
/// The same sum as Horner's rule to rounding, but its dependent chain is about log₂ of the
/// degree long instead of the degree. The gather runs [`power_by_logarithm`] in every lane of
/// every row with a lobe, and as two chains of 13 dependent multiply-adds (Horner's rule, to
/// degree 13 in both series) its adds waited on each other: on a glossy scene with non-integer
/// exponents they were the hottest instructions of `ir`'s row loop (docs/performance.md,
/// "Nineteenth round").
#[inline(always)]
fn estrin<const N: usize>(c: &[f64; N], z: f64) -> f64 {
    // N ≤ 16: four levels of pairing.
    let mut terms = [0.0f64; 16];
    terms[..N].copy_from_slice(c);
    let mut n = N;
    let mut power = z;
    while n > 1 {
        for i in 0..n.div_ceil(2) {
            let high = if 2 * i + 1 < n { terms[2 * i + 1] } else { 0.0 };
            terms[i] = terms[2 * i] + high * power;
        }
        n = n.div_ceil(2);
        power *= power;
    }
    terms[0]
}

/// x^n for x in (0, 1] and n ≥ 0: 2^(n log₂ x) in plain f64 operations, no libm, so the
/// gather's lanes raise to a non-integer Phong exponent without a call (the AVX2 build runs it
/// 4 lanes wide, AVX-512 8) and without the squarings of ⌊n⌋; relative error below 1e-11 for
/// n up to 2²⁰ (tested against `powf`, which [`power`] keeps for one value at a time); 0 where
/// x is below the smallest normal f64 or the power is.
///
/// log₂ x = e + log₂ m with x = m 2^e, m in [√½, √2), and log₂ m = (2/ln 2) atanh s,
/// s = (m − 1)/(m + 1), |s| ≤ 0.172, by its odd series to s¹⁹ ([`ATANH_SERIES`]), accurate
/// relative to log₂ m, so that t = n log₂ x keeps its relative precision however large n is
/// (an error ε in log₂ x is an error n·ε in t: to s¹³, enough for n < 1, it was 8e-11 at
/// n = 1846); 2^t = 2^k e^(r ln 2), k = ⌊t + ½⌋, r = t − k in [−½, ½), by [`EXP_TAYLOR`];
/// both sums by [`estrin`]. The integers move between f64 and the exponent field by the bits
/// of 2⁵² + i, so no lane leaves the vector unit.
#[inline(always)]
pub(crate) fn power_by_logarithm(x: f64, n: f64) -> f64 {
    let bits = x.to_bits();
    let mantissa = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    let high = mantissa > std::f64::consts::SQRT_2;
    let m = if high { mantissa * 0.5 } else { mantissa };
    // e + 1023 (+1 where m was halved), as a float.
    let biased = f64::from_bits(TWO_52.to_bits() | (bits >> 52)) - TWO_52;
    let e = biased - 1023.0 + if high { 1.0 } else { 0.0 };
    let s = (m - 1.0) / (m + 1.0);
    let series = estrin(&ATANH_SERIES, s * s);
    let log2 = e + (2.0 / std::f64::consts::LN_2) * (s * series);
    let t = n * log2;
    let k = (t + 0.5).floor();
    let exp = estrin(&EXP_TAYLOR, (t - k) * std::f64::consts::LN_2);
    // 2^k from k + 1023 in the exponent field (k ≥ −1022; below, the power is 0).
    let scale = f64::from_bits(((k + 1023.0) + TWO_52).to_bits() << 52);
    if x >= f64::MIN_POSITIVE && k >= -1022.0 {
        exp * scale
    } else {
        0.0
    }
}

#[cfg(test)]
mod power_tests {
    use super::power;
    use crate::material::test_support::SplitMix64;

    #[test]
    fn squarings_agree_with_powf() {
        let mut rng = SplitMix64::new(3);
        for n in [
            0.0f32, 1.0, 2.0, 3.0, 20.0, 200.0, 1e4, 12_345.0, 1e6, 20.5, 96.078_43,
        ] {
            for _ in 0..2000 {
                // Cosines spread over (0, 1], most of them near 1 where a sharp lobe lives.
                let t = rng.next_f64();
                let x = (1.0 - t * t * t).max(1e-300);
                let (got, want) = (power(x, n), x.powf(n as f64));
                // The doc's bound, 2n·2⁻⁵³, with room for powf's own rounding.
                let bound = (2.0 * n as f64 + 8.0) * f64::EPSILON / 2.0;
                if want > 1e-290 {
                    assert!(
                        ((got - want) / want).abs() <= bound,
                        "{x}^{n}: {got} against powf's {want}"
                    );
                } else {
                    assert!(got <= 1e-280, "{x}^{n}: {got} against powf's {want}");
                }
            }
        }
        assert_eq!(power(1.0, 1e4), 1.0);
        assert_eq!(power(0.5, 0.0), 1.0);
    }

    #[test]
    fn powers_by_logarithm_agree_with_powf() {
        use super::power_by_logarithm;
        let mut rng = SplitMix64::new(5);
        let mut next = || rng.next_f64();
        for i in 0..300_000 {
            // x log-uniform over (1e-300, 1], and near 1, where a sharp lobe lives; n a fraction,
            // up to 10⁴, and up to 2²⁰ (the exponents the lanes take).
            let x = if i % 2 == 0 {
                10f64.powf(-300.0 * next())
            } else {
                1.0 - next() * 1e-6
            };
            let n = match i % 3 {
                0 => next(),
                1 => 1e4 * next(),
                _ => (1u32 << 20) as f64 * next(),
            };
            let (got, want) = (power_by_logarithm(x, n), x.powf(n));
            if want > 1e-300 {
                assert!(
                    ((got - want) / want).abs() <= 1e-11,
                    "{x}^{n}: {got} against powf's {want}"
                );
            } else {
                assert!(got <= 1e-290, "{x}^{n}: {got} against powf's {want}");
            }
        }
        assert_eq!(power_by_logarithm(1.0, 0.75), 1.0);
        assert_eq!(power_by_logarithm(1.0, 1e6), 1.0);
        assert_eq!(power_by_logarithm(0.25, 0.5), 0.5);
        assert_eq!(power_by_logarithm(0.5, 20.0), 0.5f64.powi(20));
        assert_eq!(power_by_logarithm(1e-310, 0.5), 0.0);
        assert_eq!(power_by_logarithm(0.5, 2000.0), 0.0);
        assert_eq!(power_by_logarithm(f64::MIN_POSITIVE, 0.0), 1.0);
    }
}
