//! Rays and self-intersection avoidance.
//!
//! Embree does nothing against a ray re-hitting the surface it leaves. We move the origin off the
//! surface along the geometric normal by an amount proportional to the floating-point spacing of
//! the hit point (Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray
//! Tracing Gems ch. 6, 2019): a fixed number of ULPs per component, and a small absolute offset near
//! the origin where ULPs vanish. The offset therefore scales with the point's magnitude, so the same
//! scene at scale 1e-3 and 1e5 behaves alike. Shadow rays offset *both* ends and stop just short of
//! the offset target.

use glam::Vec3;

/// A ray segment `origin + t·dir`, `t ∈ [t_min, t_max]`. `dir` need not be unit length; `t` is in
/// units of `dir`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point.
    pub origin: Vec3,
    /// Direction (any non-zero length).
    pub dir: Vec3,
    /// Start of the segment.
    pub t_min: f32,
    /// End of the segment (`f32::INFINITY` for an unbounded ray).
    pub t_max: f32,
}

/// Fraction of a shadow segment left out at its far end: the target surface itself must not count
/// as an occluder. Both ends are already offset off their surfaces, so this only has to absorb the
/// rounding of the intersection distance (Embree reports t = 2.9999998 for a triangle at 3).
const SHADOW_END: f32 = 1.0 - 1.0 / 65536.0;

impl Ray {
    /// An unbounded ray from `origin` along `dir`.
    #[inline]
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Ray {
            origin,
            dir,
            t_min: 0.0,
            t_max: f32::INFINITY,
        }
    }

    /// A ray leaving a point `p` that has no surface normal (a point or spot light) but may lie
    /// on a surface (a light placed exactly on a wall): the segment starts at
    /// t_min = `point_self_intersection_distance(p) / |dir|`, so the surface through `p` is not
    /// hit at the rounding of t = 0, while any surface farther away is.
    pub fn leaving_point(p: Vec3, dir: Vec3) -> Self {
        Ray {
            t_min: point_self_intersection_distance(p) / dir.length(),
            ..Ray::new(p, dir)
        }
    }

    /// A ray leaving surface point `p` (geometric normal `ng`) in direction `dir`; the origin is
    /// offset to the side of the surface `dir` points to (the far side for transmission).
    #[inline]
    pub fn spawn(p: Vec3, ng: Vec3, dir: Vec3) -> Self {
        Ray::new(offset_ray_origin(p, ng, dir), dir)
    }

    /// A ray leaving `p` in direction `dir`, ending at distance `t_max` (in units of `dir`).
    pub fn spawn_bounded(p: Vec3, ng: Vec3, dir: Vec3, t_max: f32) -> Self {
        Ray {
            t_max,
            ..Ray::spawn(p, ng, dir)
        }
    }

    /// Shadow segment from surface point `p` (normal `ng`) to `target`, which lies on a surface
    /// with normal `ng_target` (or is a point light: pass `None`). Both ends are offset toward each
    /// other's side, and the segment stops just short of the offset target.
    #[inline(always)]
    pub fn shadow(p: Vec3, ng: Vec3, target: Vec3, ng_target: Option<Vec3>) -> Self {
        let (origin, end) = Ray::shadow_ends(p, ng, target, ng_target);
        Ray::segment(origin, end)
    }

    /// The two offset ends of [`Ray::shadow`], for a caller that hands segments to
    /// [`crate::embree::SegmentPackets`].
    #[inline(always)]
    pub fn shadow_ends(p: Vec3, ng: Vec3, target: Vec3, ng_target: Option<Vec3>) -> (Vec3, Vec3) {
        let origin = offset_ray_origin(p, ng, target - p);
        let end = match ng_target {
            Some(n) => offset_ray_origin(target, n, p - target),
            None => target,
        };
        (origin, end)
    }

    /// Shadow segment between two points that are already offset off their surfaces (see
    /// [`Ray::shadow`]); for gathering many VPLs at one point, both offsets are computed once.
    #[inline]
    pub fn segment(origin: Vec3, end: Vec3) -> Self {
        Ray {
            origin,
            dir: end - origin,
            t_min: 0.0,
            t_max: SHADOW_END,
        }
    }

    /// Point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// How far a hit on a surface through `p` can be computed from `p` by rounding alone, with the
/// constants of [`offset_ray_origin`]: 256 ULPs of the largest coordinate of `p`, and at least
/// 2^-16 · √3 (the fixed offset near the origin, on all three axes). Along directions within
/// about 1/256 rad of the surface the rounding of t can exceed this (a set of tiny measure).
pub fn point_self_intersection_distance(p: Vec3) -> f32 {
    let m = p.abs().max_element();
    let ulp = f32::from_bits(m.to_bits() + 1) - m;
    (256.0 * ulp).max(3f32.sqrt() / 65536.0)
}

// Constants from the chapter: below `ORIGIN` in magnitude ULPs become too small, so a fixed
// offset of `FLOAT_SCALE` is used; elsewhere the offset is `INT_SCALE` ULPs along n.
const ORIGIN: f32 = 1.0 / 32.0;
const FLOAT_SCALE: f32 = 1.0 / 65536.0;
const INT_SCALE: f32 = 256.0;

/// Wächter–Binder origin offset: `p` moved off its surface (geometric normal `ng`) to the side that
/// `dir` points to.
#[inline(always)]
pub fn offset_ray_origin(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    let n = if ng.dot(dir) < 0.0 { -ng } else { ng };
    // The offset in ULPs, clamped to ±INT_SCALE: the same as a plain `as i32` for a unit
    // normal (every caller's), and defined for anything else (NaN gives −INT_SCALE).
    // On x86-64, the three axes (and a fourth, 0) as one SSE2 register: the scalar version's
    // three saturating conversions and selects were about 60 instructions a call
    // (docs/performance.md, "Seventh round"). Every lane computes what `offset_axis` computes.
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    // SAFETY: SSE2 is part of the x86-64 baseline, so every CPU this binary runs on has these
    // instructions; the intrinsics touch registers only (no pointers).
    unsafe {
        use std::arch::x86_64::*;
        let (p4, n4) = (
            _mm_set_ps(0.0, p.z, p.y, p.x),
            _mm_set_ps(0.0, n.z, n.y, n.x),
        );
        let scaled = _mm_mul_ps(_mm_set1_ps(INT_SCALE), n4);
        let of = _mm_cvttps_epi32(_mm_min_ps(
            _mm_max_ps(scaled, _mm_set1_ps(-INT_SCALE)),
            _mm_set1_ps(INT_SCALE),
        ));
        let bits = _mm_castps_si128(p4);
        let negative = _mm_castps_si128(_mm_cmplt_ps(p4, _mm_setzero_ps()));
        let shifted = _mm_or_si128(
            _mm_and_si128(negative, _mm_sub_epi32(bits, of)),
            _mm_andnot_si128(negative, _mm_add_epi32(bits, of)),
        );
        let magnitude = _mm_andnot_ps(_mm_set1_ps(-0.0), p4);
        let near = _mm_cmplt_ps(magnitude, _mm_set1_ps(ORIGIN));
        let fixed = _mm_add_ps(p4, _mm_mul_ps(_mm_set1_ps(FLOAT_SCALE), n4));
        let moved = _mm_or_ps(
            _mm_and_ps(near, fixed),
            _mm_andnot_ps(near, _mm_castsi128_ps(shifted)),
        );
        Vec3::new(
            _mm_cvtss_f32(moved),
            _mm_cvtss_f32(_mm_shuffle_ps::<0b01_01_01_01>(moved, moved)),
            _mm_cvtss_f32(_mm_movehl_ps(moved, moved)),
        )
    }
    #[cfg(not(target_arch = "x86_64"))]
    offset_ray_origin_by_axis(p, ng, dir)
}

/// [`offset_ray_origin`] one axis at a time (`offset_axis`), bitwise the same: for loops over
/// many rays' lanes, which the compiler vectorises across the rays (the SSE2 form's intrinsics
/// keep such a loop scalar).
#[inline(always)]
pub fn offset_ray_origin_by_axis(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    let n = if ng.dot(dir) < 0.0 { -ng } else { ng };
    Vec3::new(
        offset_axis(p.x, n.x),
        offset_axis(p.y, n.y),
        offset_axis(p.z, n.z),
    )
}

/// One axis of [`offset_ray_origin`], scalar: coordinate `p` moved along normal component `n`
/// (already turned to the side of the direction). The version other architectures and loops
/// over lanes run; it and the SSE2 lanes are tested against the definition.
#[inline(always)]
fn offset_axis(p: f32, n: f32) -> f32 {
    if p.abs() < ORIGIN {
        return p + FLOAT_SCALE * n;
    }
    // The clamped offset's integer part, what `as i32` gives, from the bits of t + 1.5·2²³
    // (t = the truncated offset, |t| ≤ 256 < 2²², so the sum is exact and its low mantissa
    // bits count t from 2²²): in a loop over lanes this vectorises, where the saturating
    // conversion of `as` was done lane by lane (3.1 % of the path tracer's time in perf).
    const MAGIC: f32 = 12_582_912.0;
    let clamped = (INT_SCALE * n).max(-INT_SCALE).min(INT_SCALE);
    let of = ((clamped.trunc() + MAGIC).to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
    let bits = p.to_bits() as i32;
    f32::from_bits(if p < 0.0 {
        bits.wrapping_sub(of)
    } else {
        bits.wrapping_add(of)
    } as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ray_leaving_a_point_on_a_surface_does_not_hit_that_surface() {
        let p = Vec3::new(0.5, 0.0, 0.5); // on the plane y = 0
        let d = Vec3::new(0.3, 1.0, -0.2);
        let r = Ray::leaving_point(p, d);
        // The plane's hit at t = 0 (and its rounding) is below t_min; a plane 1e-3 away is not.
        assert!(r.t_min > 0.0 && r.t_min * d.length() < 1e-4);
        let far = Vec3::new(3e5, 1e6, -2e5);
        assert!(point_self_intersection_distance(far) >= 256.0 * 0.0625);
    }

    #[test]
    fn offset_moves_to_the_side_of_the_direction() {
        for scale in [1e-3f32, 1.0, 1e5] {
            let p = Vec3::new(0.3, 0.7, 0.1) * scale;
            let n = Vec3::Y;
            let up = offset_ray_origin(p, n, Vec3::new(0.1, 1.0, 0.0));
            let down = offset_ray_origin(p, n, Vec3::new(0.1, -1.0, 0.0));
            assert!(up.y > p.y && down.y < p.y, "scale {scale}");
            // Relative size of the offset stays tiny at every scale.
            assert!((up.y - p.y).abs() < 1e-3 * scale.max(1.0 / 32.0));
        }
    }

    #[test]
    fn shadow_segment_stops_short_of_target() {
        let r = Ray::shadow(
            Vec3::ZERO,
            Vec3::Y,
            Vec3::new(0.0, 2.0, 0.0),
            Some(-Vec3::Y),
        );
        let end = r.at(r.t_max);
        assert!(end.y < 2.0 && end.y > 1.99);
        assert!(r.origin.y > 0.0);
    }

    /// The offset by its definition, one axis at a time with `as i32`'s saturating conversion:
    /// the SSE2 lanes ([`offset_ray_origin`]) and [`offset_ray_origin_by_axis`] must give its
    /// bits.
    fn offset_by_definition(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
        let axis = |p: f32, n: f32| {
            if p.abs() < ORIGIN {
                return p + FLOAT_SCALE * n;
            }
            let of = (INT_SCALE * n).max(-INT_SCALE).min(INT_SCALE) as i32;
            let bits = p.to_bits() as i32;
            f32::from_bits(if p < 0.0 {
                bits.wrapping_sub(of)
            } else {
                bits.wrapping_add(of)
            } as u32)
        };
        let n = if ng.dot(dir) < 0.0 { -ng } else { ng };
        Vec3::new(axis(p.x, n.x), axis(p.y, n.y), axis(p.z, n.z))
    }

    #[test]
    fn offset_is_bitwise_its_definition() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / 16_777_216.0 * 2.0 - 1.0
        };
        let scales = [0.0, 1e-30, 1e-3, 0.03125, 0.5, 1.0, 3.0, 1e4, 1e30];
        for k in 0..20_000 {
            let scale = scales[k % scales.len()];
            let p = Vec3::new(next(), next(), next()) * scale;
            let n = Vec3::new(next(), next(), next()).normalize_or(Vec3::Z);
            let dir = Vec3::new(next(), next(), next());
            // Unit normals, and (every fourth) normals of any length, NaN among them, whose
            // offsets the clamp bounds.
            let n = match k % 8 {
                3 => n * 1e3,
                7 => n * f32::NAN,
                _ => n * (1.0 + (k % 4) as f32 * 0.01),
            };
            let want = offset_by_definition(p, n, dir).to_array().map(f32::to_bits);
            for got in [
                offset_ray_origin(p, n, dir),
                offset_ray_origin_by_axis(p, n, dir),
            ] {
                assert_eq!(
                    got.to_array().map(f32::to_bits),
                    want,
                    "p {p:?} n {n:?} dir {dir:?}"
                );
            }
        }
        // Axis-aligned normals, signed zeros and the boundary of the fixed offset.
        for p in [
            Vec3::new(-0.0, 0.0, 1.0 / 32.0),
            Vec3::new(-1.0 / 32.0, 2.0, -5.0),
        ] {
            for n in [Vec3::X, -Vec3::Y, Vec3::Z] {
                let want = offset_by_definition(p, n, Vec3::ONE)
                    .to_array()
                    .map(f32::to_bits);
                for got in [
                    offset_ray_origin(p, n, Vec3::ONE),
                    offset_ray_origin_by_axis(p, n, Vec3::ONE),
                ] {
                    assert_eq!(got.to_array().map(f32::to_bits), want, "p {p:?} n {n:?}");
                }
            }
        }
    }
}
