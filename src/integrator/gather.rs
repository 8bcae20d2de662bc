//! One VPL against the 8 receivers of a gather, lane-parallel.
//!
//! The common VPL contribution, a VPL that radiates uniformly over its lit side (diffuse surface
//! or area emitter, [`crate::vpl::Vpl::uniform`]) seen by a diffuse receiver y, is
//!
//!   c = (u ρ_y/π) · min{G, b},  G = |cos θ_x| |cos θ_y| / ‖x − y‖²,  u = α f_x (or α L_e),
//!
//! nonzero only where y sees x from the side it is seen from and x lights y's side. Here it is
//! computed for all lanes at once, structure of arrays, with no branch: every lane runs the same
//! arithmetic and a mask says which contributions exist. Each lane runs
//! [`uniform_contribution`], the same function the scalar
//! `InstantRadiosity::unoccluded_contribution` calls, so a lane's value is bitwise the scalar
//! one; the loops are plain enough for the compiler to vectorise in the AVX2 build
//! ([`crate::simd`]). The two hottest, a uniform VPL's row and culling's decisions, also have
//! forms in AVX2 intrinsics (`avx2`), bitwise these, used where the CPU has AVX2; the row also
//! has a form that computes two VPLs' rows at once in AVX-512 (`avx512`), used where the CPU has
//! AVX-512F and DQ.
//!
//! Where either end has a connectable Phong lobe (a glossy receiver, or a VPL on a glossy
//! surface), f = ρ/π + k_s (n+2)/(2π) cos^n α replaces ρ/π at that end, and
//! [`lobe_contributions`] computes the row in lanes too, in the operations of
//! [`crate::material::Glossy::eval`] (cos^n α in f64: squarings for an integer n, and for
//! another a polynomial power within 1e-11 of the `powf` the scalar lobe keeps). Before,
//! such pairs were computed a receiver at a time, and on `scenes/cornell-glossy` the general
//! path with its Phong lobes was 35 % of `ir`'s time (docs/performance.md, "Eighteenth round").
//! An emitter VPL of a point or spot light ([`DeltaVpl`]: no cosine at x, G unbounded) is a
//! lane row too, through the same function ([`delta_geometry`]) as the general path's for a
//! diffuse receiver; before, such rows were computed a receiver at a time (4 % of `ir`'s time
//! in a point-lit Cornell box).
//! Where the CPU has AVX-512, the gather's row loop is compiled for it whenever a row has a
//! lobe (`crate::simd::with_avx512_if`), so the lobes' f64 stages run 8 lanes per instruction
//! instead of 4: the same IEEE operations, bitwise the same rows (tested).

use crate::material::lobes::PhongLobe;
use crate::material::luminance;
use crate::material::power_by_logarithm;
#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
use crate::vpl::{PhongVpl, UniformVpl};
use glam::Vec3;

/// Receivers of one gather, by lane.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ReceiverLanes {
    /// Position.
    pub p: [[f32; 8]; 3],
    /// Geometric normal.
    pub ng: [[f32; 8]; 3],
    /// Shading normal.
    pub ns: [[f32; 8]; 3],
    /// wo · n_g: the side the receiver is seen from.
    pub side: [f32; 8],
    /// wo · n_s (the local z of wo).
    pub wo_z: [f32; 8],
    /// ρ/π of a diffuse receiver.
    pub albedo: [[f32; 8]; 3],
    /// The lane holds a diffuse receiver whose ρ/π contributes (a [`LaneMask`] word): computed
    /// here.
    pub active: LaneMask,
}

impl ReceiverLanes {
    /// Puts a diffuse receiver (ρ/π = `albedo`) in lane `l`.
    pub fn set(
        &mut self,
        l: usize,
        p: Vec3,
        ng: Vec3,
        ns: Vec3,
        side: f32,
        wo_z: f32,
        albedo: Vec3,
    ) {
        for (a, v) in [
            (&mut self.p, p),
            (&mut self.ng, ng),
            (&mut self.ns, ns),
            (&mut self.albedo, albedo),
        ] {
            put_lane(a, l, v);
        }
        self.side[l] = side;
        self.wo_z[l] = wo_z;
        self.active[l] = LIVE;
    }

    /// Lane `l`'s receiver.
    #[inline(always)]
    pub fn point(&self, l: usize) -> ReceiverPoint {
        ReceiverPoint {
            p: lane(&self.p, l),
            ng: lane(&self.ng, l),
            ns: lane(&self.ns, l),
            side: self.side[l],
            wo_z: self.wo_z[l],
        }
    }
}

/// Lane `l` of a vector by channel.
#[inline(always)]
fn lane(a: &[[f32; 8]; 3], l: usize) -> [f32; 3] {
    [a[0][l], a[1][l], a[2][l]]
}

/// Sets lane `l` of a vector by channel to `v`.
#[inline(always)]
fn put_lane(a: &mut [[f32; 8]; 3], l: usize, v: Vec3) {
    a[0][l] = v.x;
    a[1][l] = v.y;
    a[2][l] = v.z;
}

/// c of uniform VPL `x` at one diffuse receiver `y` (ρ/π = `albedo`), bound `b`, and
/// whether it exists and is worth a shadow ray (see [`super::contributes`]): the
/// [`uniform_geometry`] of the pair and the [`bounded_value`] of u ρ/π.
/// The one definition serves the lanes and the scalar path, so both give the same bits.
#[inline(always)]
pub(super) fn uniform_contribution(
    x: &UniformVpl,
    y: &ReceiverPoint,
    albedo: [f32; 3],
    b: f32,
) -> (bool, [f32; 3]) {
    let geometry = uniform_geometry(x, y, b);
    let (contributes, c) = bounded_value(x.radiated, albedo, geometry.g);
    (geometry.exists & contributes, c)
}

/// A receiver y as a uniform VPL's contribution sees it.
#[derive(Clone, Copy, Debug)]
pub(super) struct ReceiverPoint {
    /// Position.
    pub p: [f32; 3],
    /// Geometric normal.
    pub ng: [f32; 3],
    /// Shading normal.
    pub ns: [f32; 3],
    /// ω_o · n_g: the side y is seen from.
    pub side: f32,
    /// ω_o · n_s.
    pub wo_z: f32,
}

/// What uniform VPL `x` and a receiver y (as in [`uniform_contribution`]) give a contribution
/// besides y's BSDF: whether the pair can exchange light, min{G, b}, and d = x − y.
#[derive(Clone, Copy, Debug)]
pub(super) struct Geometry {
    /// y sees x from the side it is seen from, reflects toward it, and x lights y's side.
    pub exists: bool,
    /// min{G, b}.
    pub g: f32,
    /// d = x − y (not normalised), for a receiver's lobe.
    pub d: [f32; 3],
}

/// The [`Geometry`] of uniform VPL `x` and receiver y, bound `b`.
///
/// With d = x − y, a cosine is d·n / ‖d‖, so G = (|d·n_x| / ‖d‖²)(|d·n_y| / ‖d‖²): one
/// division and no square root, and the side tests take the signs of d's dot products. ‖d‖² is
/// held at the smallest normal float or above, so each factor stays finite (at most 1/‖d‖, or
/// ‖d‖ / `f32::MIN_POSITIVE` below that) and a grazing cosine of exactly 0 gives G = 0, never
/// 0 · ∞.
#[inline(always)]
pub(super) fn uniform_geometry(x: &UniformVpl, y: &ReceiverPoint, b: f32) -> Geometry {
    let ReceiverPoint {
        p,
        ng,
        ns,
        side,
        wo_z,
    } = *y;
    let dx = x.p.x - p[0];
    let dy = x.p.y - p[1];
    let dz = x.p.z - p[2];
    let d2 = dx * dx + dy * dy + dz * dz;
    // y reflects only on the side it is seen from (`!(… <= 0)`: a NaN passes, to be counted).
    let seen_side = !((dx * ng[0] + dy * ng[1] + dz * ng[2]) * side <= 0.0);
    let dot_y = dx * ns[0] + dy * ns[1] + dz * ns[2];
    let reflects = dot_y * wo_z > 0.0;
    // x lights only the side its light arrived on (an emitter: its front); d points away from x.
    let dot_x = -(dx * x.n.x + dy * x.n.y + dz * x.n.z);
    // (Both sides are computed and one is selected: no branch in the lane loop.)
    let dot_xg = -(dx * x.ng.x + dy * x.ng.y + dz * x.ng.z);
    let arrived_side = !(dot_xg * x.arrived.0 <= 0.0) & !(dot_x * x.arrived.1 <= 0.0);
    let front = !(dot_x <= 0.0);
    let lit_side = (x.surface & arrived_side) | (!x.surface & front);
    let inv = 1.0 / d2.max(f32::MIN_POSITIVE);
    let g = ((dot_x.abs() * inv) * (dot_y.abs() * inv)).min(b);
    Geometry {
        exists: (d2 > 0.0) & seen_side & lit_side & reflects,
        g,
        d: [dx, dy, dz],
    }
}

/// c = u f g by channel for a VPL radiating `radiated` (u), a receiver's BSDF value `f` and
/// g = min{G, b}, and whether c is worth a shadow ray: not finite (to be counted), or positive
/// in some channel.
#[inline(always)]
pub(super) fn bounded_value(radiated: Vec3, f: [f32; 3], g: f32) -> (bool, [f32; 3]) {
    let c = [
        radiated.x * f[0] * g,
        radiated.y * f[1] * g,
        radiated.z * f[2] * g,
    ];
    let finite = c[0].is_finite() & c[1].is_finite() & c[2].is_finite();
    let max = if c[0] > if c[1] > c[2] { c[1] } else { c[2] } {
        c[0]
    } else if c[1] > c[2] {
        c[1]
    } else {
        c[2]
    };
    (!finite | (max > 0.0), c)
}

/// An emitter VPL of a point or spot light: no surface, so no cosine at x and G is not bounded
/// (its clamped-away energy could not be added back: no residual ray can hit a point). Its
/// value at a receiver y is I(−ω) Φ f |cos θ_y| / ‖x − y‖² with I the light's
/// [`crate::light::Light::emitted_toward`].
#[derive(Clone, Copy, Debug)]
pub(super) struct DeltaVpl {
    /// Position.
    pub p: Vec3,
    /// The VPL's flux weight Φ.
    pub flux: Vec3,
    /// The light it sits on (point or spot).
    pub light: crate::light::Light,
}

impl DeltaVpl {
    /// The view of `vpl` if it is an emitter VPL of a point or spot light in `lights`.
    #[inline(always)]
    pub fn of(vpl: &crate::vpl::Vpl, lights: &[crate::light::Light]) -> Option<DeltaVpl> {
        match vpl.kind {
            crate::vpl::VplKind::Emitter { light, delta: true } => Some(DeltaVpl {
                p: vpl.p,
                flux: vpl.flux,
                light: *lights.get(light as usize)?,
            }),
            _ => None,
        }
    }
}

/// The [`Geometry`] of delta VPL `x` and receiver y (g = |cos θ_y| / ‖d‖², unbounded; `exists`
/// where d ≠ 0, y is seen from the side x is on and reflects toward x), and what x radiates
/// toward y, Φ ⊙ I(−ω). In the operations of the general per-receiver path it replaced (the
/// unit ω = d/‖d‖ first, the side tests on ω), which now calls it too: the lanes and that path
/// give the same bits.
#[inline(always)]
pub(super) fn delta_geometry(x: &DeltaVpl, y: &ReceiverPoint) -> (Geometry, Vec3) {
    let d = x.p - Vec3::from_array(y.p);
    let d2 = d.length_squared();
    let w = d / d2.sqrt();
    let seen_side = !(w.dot(Vec3::from_array(y.ng)) * y.side <= 0.0);
    let cos_y = w.dot(Vec3::from_array(y.ns));
    let reflects = cos_y * y.wo_z > 0.0;
    let radiated = x.flux * x.light.emitted_toward(x.p, -w);
    let geometry = Geometry {
        exists: (d2 > 0.0) & seen_side & reflects,
        g: super::instant_radiosity::geometric_term(1.0, cos_y, d2),
        d: d.to_array(),
    };
    (geometry, radiated)
}

/// [`uniform_contribution`] of `vpl` at the active lanes of `r`, bound `b`, into one row of
/// the table: `live[l]` set when lane l's contribution exists and is worth a shadow ray, `value`
/// its c (written in place, rather than a 104-byte row returned and copied into the table).
#[inline(always)]
pub(super) fn uniform_contributions(
    vpl: &UniformVpl,
    r: &ReceiverLanes,
    b: f32,
    live: &mut LaneMask,
    value: &mut [[f32; 8]; 3],
) {
    // A copy, so the compiler sees the VPL fixed while the row is written. Without it and the
    // branch-free lit-side select, this loop ran a lane at a time (callgrind, Cornell box 64²,
    // 8 passes, 96 paths: 3 488.4 M instructions against 2 661.9 M; docs/performance.md).
    let vpl = *vpl;
    for l in 0..8 {
        let (m, c) = uniform_contribution(&vpl, &r.point(l), lane(&r.albedo, l), b);
        live[l] = r.active[l] & mask_of(m);
        for k in 0..3 {
            value[k][l] = c[k];
        }
    }
}

/// The connectable Phong lobes of a gather's glossy receivers, by lane
/// ([`crate::material::lobes::PhongLobe`]; k_s = 0 and n = 0 at a lane without one).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PhongLanes {
    /// k_s.
    pub ks: [[f32; 8]; 3],
    /// (n+2)/(2π).
    pub scale: [f64; 8],
    /// ⌊n⌋.
    pub exponent: [u32; 8],
    /// n − ⌊n⌋.
    pub fraction: [f64; 8],
    /// ω_o in the receiver's shading frame.
    pub wo: [[f32; 8]; 3],
    /// The frame's tangents (its normal is the shading normal of [`ReceiverLanes`]).
    pub s: [[f32; 8]; 3],
    pub t: [[f32; 8]; 3],
    /// Squarings that raise every lane with an integer n to its n: the bits of the largest.
    pub squarings: u32,
}

impl PhongLanes {
    /// Puts the lobe of a receiver seen along `wo` (local), frame tangents `s` and `t`, in lane
    /// `l` (whose position, normals and ρ/π go to [`ReceiverLanes::set`]).
    pub fn set(&mut self, l: usize, lobe: &PhongLobe, wo: Vec3, s: Vec3, t: Vec3) {
        for (a, v) in [
            (&mut self.ks, lobe.ks),
            (&mut self.wo, wo),
            (&mut self.s, s),
            (&mut self.t, t),
        ] {
            put_lane(a, l, v);
        }
        self.scale[l] = lobe.scale;
        (self.exponent[l], self.fraction[l]) = lobe.exponent;
        self.squarings = self.squarings.max(squarings(lobe.exponent));
    }
}

/// The VPL of a row of [`lobe_contributions`].
#[derive(Clone, Copy, Debug)]
pub(super) enum LobeSource<'a> {
    /// One that radiates uniformly.
    Uniform(&'a UniformVpl),
    /// One on a connectable Phong lobe.
    Phong(&'a PhongVpl),
    /// One of a point or spot light.
    Delta(&'a DeltaVpl),
}

/// The contributions of a VPL at receivers where either end may have a connectable Phong lobe:
/// lane l's c = u_l f_l min{G, b} with the pair's [`uniform_geometry`] (of the uniform VPL, or
/// of `at` for a Phong VPL), or c = u_l f_l G with its [`delta_geometry`] for a point or spot
/// light's VPL, and
///
///   f = ρ/π + k_s · ((n+2)/(2π) · cos^n α) as f32,  cos α = R(ω_o)·ω_i / √(|R(ω_o)|² |ω_i|²),
///
/// at a receiver with a lobe in `phong` (ω_o its own, ω_i = d = x − y, both in its shading
/// frame), else f = ρ/π; and u = α Φ ⊙ f_c(ω_o = −d, ω_in) in x's frame for a Phong VPL,
/// Φ ⊙ I(−ω) for a delta VPL, else the uniform VPL's `radiated`. Each lobe takes the operations of
/// [`crate::material::Glossy::eval`] for its local directions, in the same order, so the same
/// bits for an integer n (its reflection onto the upper side changes signs only, which no
/// product or sum here sees; cos α ≤ 0 gives the lobe 0), and for another n within 1e-11 of
/// its `powf`. A diffuse lane's f is ρ/π + 0 where other lanes have lobes: bitwise its
/// [`uniform_contributions`] value, so a receiver's contributions do not depend on its
/// neighbours. In stages over the lanes (geometry, cosines, powers, values), each a loop the
/// AVX2 build runs 8 wide; the squarings are one loop for all lanes, as many as the largest
/// integer n has bits (a bit of 0 multiplies nothing, so a lane's product is that of its own n).
#[inline(always)]
pub(super) fn lobe_contributions(
    vpl: LobeSource<'_>,
    r: &ReceiverLanes,
    phong: Option<&PhongLanes>,
    b: f32,
    live: &mut LaneMask,
    value: &mut [[f32; 8]; 3],
) {
    let (mut exists, mut g, mut d) = ([0u32; 8], [0.0f32; 8], [[0.0f32; 3]; 8]);
    // u at the VPL: a uniform VPL's `radiated`, else filled below.
    let mut radiated = [Vec3::ZERO; 8];
    let source = match vpl {
        LobeSource::Uniform(x) | LobeSource::Phong(PhongVpl { at: x, .. }) => {
            for l in 0..8 {
                let geometry = uniform_geometry(x, &r.point(l), b);
                exists[l] = mask_of(geometry.exists);
                g[l] = geometry.g;
                d[l] = geometry.d;
            }
            radiated = [x.radiated; 8];
            match vpl {
                LobeSource::Phong(p) => Some(p),
                _ => None,
            }
        }
        LobeSource::Delta(x) => {
            for l in 0..8 {
                let (geometry, u) = delta_geometry(x, &r.point(l));
                exists[l] = mask_of(geometry.exists);
                g[l] = geometry.g;
                d[l] = geometry.d;
                radiated[l] = u;
            }
            None
        }
    };
    // f at the receivers (a loop, not `std::array::from_fn`: its closure can stay out of line,
    // in baseline code).
    let mut f = [[0.0f32; 3]; 8];
    for (l, f) in f.iter_mut().enumerate() {
        *f = lane(&r.albedo, l);
    }
    if let Some(phong) = phong {
        let (mut cosine, mut positive) = ([0.0f64; 8], [false; 8]);
        for l in 0..8 {
            let [dx, dy, dz] = d[l];
            // d in the shading frame (Frame::to_local's sums; its z is d·n_s).
            let local = |a: &[[f32; 8]; 3]| dx * a[0][l] + dy * a[1][l] + dz * a[2][l];
            let d_local = [local(&phong.s), local(&phong.t), local(&r.ns)];
            (cosine[l], positive[l]) = phong_cosine(lane(&phong.wo, l), d_local);
        }
        let exponent = (&phong.exponent, &phong.fraction);
        let power = phong_powers(cosine, positive, exponent, phong.squarings);
        for l in 0..8 {
            let ks = lane(&phong.ks, l);
            f[l] = phong_value(f[l], ks, phong.scale[l], power[l]);
        }
    }
    // u at a Phong VPL.
    if let Some(source) = source {
        let (mut cosine, mut positive) = ([0.0f64; 8], [false; 8]);
        let (s, t, n, wi) = (source.s, source.t, source.at.n, source.wi.to_array());
        for l in 0..8 {
            // −d in x's frame.
            let [dx, dy, dz] = d[l].map(|v| -v);
            let local = |a: Vec3| dx * a.x + dy * a.y + dz * a.z;
            (cosine[l], positive[l]) = phong_cosine([local(s), local(t), local(n)], wi);
        }
        let lobe = &source.lobe;
        let (whole, fraction) = ([lobe.exponent.0; 8], [lobe.exponent.1; 8]);
        let power = phong_powers(
            cosine,
            positive,
            (&whole, &fraction),
            squarings(lobe.exponent),
        );
        for l in 0..8 {
            let f_x = phong_value(
                lobe.kd_pi.to_array(),
                lobe.ks.to_array(),
                lobe.scale,
                power[l],
            );
            radiated[l] = source.flux * Vec3::from_array(f_x);
        }
    }
    for l in 0..8 {
        let (contributes, c) = bounded_value(radiated[l], f[l], g[l]);
        // (u and f each worth something, as the general path asks before it multiplies.)
        let ends = super::contributes(radiated[l]) & super::contributes(Vec3::from_array(f[l]));
        live[l] = r.active[l] & exists[l] & mask_of(ends & contributes);
        for k in 0..3 {
            value[k][l] = c[k];
        }
    }
}

/// cos α = R(ω_o)·ω_i / √(|R(ω_o)|² |ω_i|²), R(ω_o) = (−x, −y, z), in f64, and whether
/// R(ω_o)·ω_i > 0: the cosine of [`crate::material::Glossy`]'s lobe, in its operations.
#[inline(always)]
fn phong_cosine(wo: [f32; 3], wi: [f32; 3]) -> (f64, bool) {
    let reflected = [-wo[0], -wo[1], wo[2]].map(f64::from);
    let wi = wi.map(f64::from);
    let dot = (reflected[0] * wi[0] + reflected[1] * wi[1]) + reflected[2] * wi[2];
    let squares = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1]) + v[2] * v[2];
    let cosine = (dot / (squares(reflected) * squares(wi)).sqrt()).min(1.0);
    (cosine, dot > 0.0)
}

/// Squarings that raise a cosine to the exponent (⌊n⌋, n − ⌊n⌋) in [`phong_powers`]: the bits of
/// an integer n, none for another (its power is [`power_by_logarithm`]'s).
#[inline(always)]
fn squarings((whole, fraction): (u32, f64)) -> u32 {
    if fraction > 0.0 {
        0
    } else {
        u32::BITS - whole.leading_zeros()
    }
}

/// cos^n α of each lane (n = `exponent.0[l]` + `exponent.1[l]`, ⌊n⌋ and n − ⌊n⌋), 0 where the
/// cosine is not positive. For an integer n in the steps of [`crate::material::Glossy`]'s
/// power: `squarings` rounds of squaring every lane's base, a lane's product taking the base
/// where its n has the round's bit (its squarings' products, in their order). For another n,
/// [`power_by_logarithm`] of the whole n, where the lobe's `powf` would be: no squarings, a
/// quarter of this function's time on a box of non-integer exponents (docs/performance.md,
/// "Nineteenth round"). Each form runs only where some lane needs it: the compiler computes a
/// loop's every branch in every lane and selects.
#[inline(always)]
fn phong_powers(
    cosine: [f64; 8],
    positive: [bool; 8],
    (exponent, fraction): (&[u32; 8], &[f64; 8]),
    squarings: u32,
) -> [f64; 8] {
    let (mut base, mut power) = (cosine, [1.0f64; 8]);
    for i in 0..squarings {
        for l in 0..8 {
            if (exponent[l] >> i) & 1 == 1 {
                power[l] *= base[l];
            }
            base[l] *= base[l];
        }
    }
    if fraction.iter().any(|&f| f > 0.0) {
        for l in 0..8 {
            if fraction[l] > 0.0 {
                power[l] = power_by_logarithm(cosine[l], f64::from(exponent[l]) + fraction[l]);
            }
        }
    }
    for l in 0..8 {
        if !positive[l] {
            power[l] = 0.0;
        }
    }
    power
}

/// ρ/π + k_s · ((n+2)/(2π) · cos^n α) as f32, by channel, as [`crate::material::Glossy::eval`]
/// forms it.
#[inline(always)]
fn phong_value(kd_pi: [f32; 3], ks: [f32; 3], scale: f64, power: f64) -> [f32; 3] {
    let lobe = (scale * power) as f32;
    [0, 1, 2].map(|k| kd_pi[k] + ks[k] * lobe)
}

/// That the CPU runs AVX2 ([`crate::simd::avx2_fma`]): asked once per gather, not once per
/// row, and only constructed by [`Avx2::detect`], so holding one is the proof the AVX2 forms
/// need.
#[derive(Clone, Copy, Debug)]
pub(super) struct Avx2(());

impl Avx2 {
    /// `Some` where the CPU has AVX2 (and `RADIANT_NO_AVX2` does not forbid it).
    #[inline(always)]
    pub fn detect() -> Option<Avx2> {
        (cfg!(target_arch = "x86_64") && crate::simd::avx2_fma()).then_some(Avx2(()))
    }
}

/// That the CPU runs AVX-512F and DQ ([`crate::simd::avx512`]), constructed only by
/// [`Avx512::detect`], as [`Avx2`].
#[derive(Clone, Copy, Debug)]
pub(super) struct Avx512(());

impl Avx512 {
    /// `Some` where the CPU has AVX-512F and DQ (and neither `RADIANT_NO_AVX512` nor
    /// `RADIANT_NO_AVX2` forbids it).
    #[inline(always)]
    pub fn detect() -> Option<Avx512> {
        (cfg!(target_arch = "x86_64") && crate::simd::avx512()).then_some(Avx512(()))
    }
}

/// [`uniform_row`] of `x[0]`, `x[1]`, … two at a time in 16 lanes, row j into `live[j]`,
/// `value[j]` and `y[j]`, as long as both VPLs of the next pair are uniform
/// ([`avx512::uniform_row_pairs`], bitwise the same rows): returns the number of rows written.
#[inline(always)]
pub(super) fn uniform_row_pairs(
    _cpu: Avx512, // the proof that the CPU has AVX-512F and DQ
    x: &[Option<UniformVpl>],
    r: &ReceiverLanes,
    b: f32,
    live: &mut [LaneMask],
    value: &mut [[[f32; 8]; 3]],
    y: &mut [[f32; 8]],
) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: an `Avx512` exists only where `avx512` found AVX-512F and DQ.
        #[allow(unsafe_code)]
        unsafe {
            avx512::uniform_row_pairs(x, r, b, live, value, y)
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (x, r, b, live, value, y);
        0
    }
}

/// [`uniform_contributions`] and then the row's [`row_luminance`] into `y`: in AVX2 where the
/// CPU has it ([`avx2::uniform_row`], bitwise the same).
#[inline(always)]
pub(super) fn uniform_row(
    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))] cpu: Option<Avx2>,
    vpl: &UniformVpl,
    r: &ReceiverLanes,
    b: f32,
    live: &mut LaneMask,
    value: &mut [[f32; 8]; 3],
    y: &mut [f32; 8],
) {
    #[cfg(target_arch = "x86_64")]
    if cpu.is_some() {
        // SAFETY: an `Avx2` exists only where `avx2_fma` found AVX2.
        #[allow(unsafe_code)]
        unsafe {
            avx2::uniform_row(vpl, r, b, live, value, y)
        };
        return;
    }
    uniform_contributions(vpl, r, b, live, value);
    *y = row_luminance(live, value);
}

/// A row's lanes as words, all ones where the lane is set and 0 where not: the form the lanes'
/// comparisons produce and their selects and masks consume, so no lane loop converts them.
/// (As bytes, `[bool; 8]`, each row was packed after its comparisons and unpacked again in
/// culling's loops: docs/performance.md, "Fifteenth round".)
pub(super) type LaneMask = [u32; 8];

/// A set lane of a [`LaneMask`].
pub(super) const LIVE: u32 = u32::MAX;

/// `b` as a [`LaneMask`] word.
#[inline(always)]
pub(super) fn mask_of(b: bool) -> u32 {
    u32::from(b).wrapping_neg()
}

/// The lanes set in `live`, as bits (lane l at bit l): the words' top bits.
#[inline(always)]
pub(super) fn lane_mask(live: &LaneMask) -> u8 {
    let mut bits = 0u8;
    for (l, &m) in live.iter().enumerate() {
        bits |= ((m >> 31) as u8) << l;
    }
    bits
}

/// The luminance of each lane's c in a row, 0 where the lane is not live (a lane without a
/// contribution may hold a NaN: a select, not a product).
#[inline(always)]
pub(super) fn row_luminance(live: &LaneMask, value: &[[f32; 8]; 3]) -> [f32; 8] {
    let mut y = [0.0f32; 8];
    for l in 0..8 {
        let lum = luminance(Vec3::new(value[0][l], value[1][l], value[2][l]));
        y[l] = f32::from_bits(lum.to_bits() & live[l]);
    }
    y
}

/// The indices of the bits set in `mask`, in increasing order.
#[inline(always)]
pub(super) fn set_bits(mut mask: u8) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let l = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            l
        })
    })
}

/// The largest of 8 values, none of them NaN, as a tree of lane-wise maxima (the compiler keeps
/// it in SIMD registers; a running maximum would be a chain of 8 dependent steps). A compare and
/// select, one `maxps` each: `f32::max`'s NaN rule cost two more instructions per step.
#[inline(always)]
fn max8(q: [f32; 8]) -> f32 {
    let max = |a: f32, b: f32| if a > b { a } else { b };
    let mut a = [0.0f32; 4];
    for i in 0..4 {
        a[i] = max(q[i], q[i + 4]);
    }
    max(max(a[0], a[2]), max(a[1], a[3]))
}

/// The unoccluded VPL contributions of one gather: a row per VPL of the subset, in subset
/// order, and in each row a lane per receiver, structure of arrays. A receiver sums its row
/// entries in row order, whatever packets their shadow rays share.
#[derive(Clone, Debug, Default)]
pub(super) struct ContributionTable {
    /// c = L_j f min{G, b} by row, channel and lane (divided by p where culling kept it).
    pub value: Vec<[[f32; 8]; 3]>,
    /// By row, a lane set where c exists and waits for its shadow ray.
    pub live: Vec<LaneMask>,
    /// By row and lane: the luminance of c, 0 where not live (for culling), written with the
    /// row ([`ContributionTable::row_slices`]).
    luminance: Vec<[f32; 8]>,
    /// The rows whose shadow rays are traced, in row order, with their live lanes as bits and
    /// whether the row is weak (kept by culling's roulette, weighted 1/p)
    /// ([`ContributionTable::select_all`] or [`ContributionTable::cull`]): the loops that build
    /// and read the segments visit these alone, not every row (with culling at the default
    /// threshold the Cornell box traces 12 % of the shadow rays it would trace without culling:
    /// docs/performance.md, "Ninth round").
    traced: Vec<(u32, u8, bool)>,
    /// By channel and lane: W_l, the sum of the unweighted terms of the weak rows (traced or
    /// not), the control variate's known integral ([`ContributionTable::sums`]).
    weak_sum: [[f32; 8]; 3],
    /// By channel and lane: the most the kept weak rows' c/p can sum to, whatever the culling
    /// number (the bound that keeps the control variate's estimate non-negative).
    weak_bound: [[f32; 8]; 3],
}

impl ContributionTable {
    /// `n` rows to be written in place, their previous contents stale (the buffers only grow):
    /// each row's live lanes, its values, and its [`row_luminance`], to be written once the
    /// other two are final (in the same loop, while the row is in cache and registers, where a
    /// pass of its own over the table cost a quarter of culling's instructions). As slices, for
    /// the gather to write two rows at once where it can.
    #[inline(always)]
    pub fn row_slices(
        &mut self,
        n: usize,
    ) -> (&mut [LaneMask], &mut [[[f32; 8]; 3]], &mut [[f32; 8]]) {
        self.live.resize(n, [0; 8]);
        self.value.resize(n, [[0.0; 8]; 3]);
        self.luminance.resize(n, [0.0; 8]);
        (&mut self.live, &mut self.value, &mut self.luminance)
    }

    /// Appends the row of one VPL (the tests build tables this way).
    #[cfg(test)]
    pub fn push(&mut self, live: [bool; 8], value: [[f32; 8]; 3]) {
        let live = live.map(mask_of);
        self.luminance.push(row_luminance(&live, &value));
        self.live.push(live);
        self.value.push(value);
    }

    /// Lane `l` of row `j` is live.
    #[cfg(test)]
    pub fn is_live(&self, j: usize, l: usize) -> bool {
        self.live[j][l] != 0
    }

    /// Row `j`'s contribution to lane `l`.
    #[inline(always)]
    pub fn get(&self, j: usize, l: usize) -> Vec3 {
        let v = &self.value[j];
        Vec3::new(v[0][l], v[1][l], v[2][l])
    }

    /// The rows to trace and their live lanes as bits, in row order, as the last
    /// [`ContributionTable::select_all`] or [`ContributionTable::cull`] chose them.
    #[inline(always)]
    pub fn traced(&self) -> impl Iterator<Item = (usize, u8)> + '_ {
        self.traced.iter().map(|&(j, m, _)| (j as usize, m))
    }

    /// Every row with a live term is traced (no culling).
    #[inline(always)]
    pub fn select_all(&mut self) {
        self.traced.clear();
        self.weak_sum = [[0.0; 8]; 3];
        self.weak_bound = [[0.0; 8]; 3];
        for (j, live) in self.live.iter().enumerate() {
            let m = lane_mask(live);
            if m != 0 {
                self.traced.push((j as u32, m, false));
            }
        }
    }

    /// Each lane's VPL sum Σ_j c_j V_j, from the visibilities of the traced rows' segments,
    /// `occluded(i)` for the i-th (the traced rows in order, each row's lanes in increasing
    /// order).
    ///
    /// A strong row's terms count as c V. Culling's roulette over the weak rows (indicator χ_j,
    /// E[χ_j] = p_j) is used as a control variate on the visibility:
    ///
    ///   Σ_weak c V  ≈  α W + Σ_weak (χ/p) c (V − α),   W = Σ_weak c,
    ///
    /// unbiased for any α that does not depend on the χ, with the variance of the roulette's
    /// sum of c (V − α)/p instead of c V/p: where a receiver sees the VPLs, the weak rows now
    /// cost almost no noise. α_l is the visible share of lane l's strong-row luminance
    /// (Σ Y V / Σ Y over the rows traced because they are strong, whatever the culling number),
    /// 0 where the lane has no strong row. It is then lowered, where needed, so that the
    /// estimate cannot be negative for any culling number: the weak rows traced give at most
    /// `weak_bound` (see [`ContributionTable::cull`]), so α·(bound − W) ≤ the strong rows' seen
    /// sum keeps every channel ≥ 0 (with a margin of 2⁻¹⁰ against rounding). Both the share and
    /// the bound depend on the strong rows and the unoccluded terms only, so α stays
    /// independent of the roulette.
    #[inline(always)]
    pub fn sums(&self, mut occluded: impl FnMut(usize) -> bool) -> [Vec3; 8] {
        // A lane's strong-row sum, its weak rows' traced (c/p) and seen (c V/p) sums, and the
        // luminance seen and traced in strong rows.
        let mut strong = [Vec3::ZERO; 8];
        let mut weak_seen = [Vec3::ZERO; 8];
        let mut weak_traced = [Vec3::ZERO; 8];
        let (mut seen, mut total) = ([0.0f32; 8], [0.0f32; 8]);
        let mut i = 0;
        for &(j, lanes, weak) in &self.traced {
            let j = j as usize;
            for lane in set_bits(lanes) {
                let c = self.get(j, lane);
                let visible = !occluded(i);
                i += 1;
                if weak {
                    weak_traced[lane] += c;
                    if visible {
                        weak_seen[lane] += c;
                    }
                } else {
                    // (`luminance` holds the rows only after `cull`; `select_all` marks no
                    // row weak, and α is then unused.)
                    let y = self.luminance.get(j).map_or(0.0, |y| y[lane]);
                    total[lane] += y;
                    if visible {
                        strong[lane] += c;
                        seen[lane] += y;
                    }
                }
            }
        }
        const MARGIN: f32 = 1.0 - 1.0 / 1024.0;
        let (w, bound) = (&self.weak_sum, &self.weak_bound);
        // A loop, not `std::array::from_fn`: its closure stayed out of line, compiled for baseline
        // x86-64 inside the AVX2 octet (1 % of `ir`'s time in perf).
        let mut sums = [Vec3::ZERO; 8];
        for (l, sum) in sums.iter_mut().enumerate() {
            // 0 where no strong row was traced (0/0) or a luminance is not finite.
            let share = seen[l] / total[l];
            let mut alpha = if (0.0..=1.0).contains(&share) {
                share
            } else {
                0.0
            };
            let w_l = Vec3::new(w[0][l], w[1][l], w[2][l]);
            let reach = Vec3::new(bound[0][l], bound[1][l], bound[2][l]) - w_l;
            for k in 0..3 {
                let floor = strong[l][k] * MARGIN;
                if reach[k] > 0.0 && alpha * reach[k] > floor {
                    alpha = floor / reach[k];
                }
            }
            *sum = strong[l] + weak_seen[l] + alpha * (w_l - weak_traced[l]);
        }
        sums
    }

    /// Shadow-ray culling, unbiased, a row at a time. With Y_jl the luminance of row j's term
    /// at lane l and C_l = Σ_j Y_jl that lane's VPL sum, a row whose live terms are all weak
    /// (0 < Y_jl < t·C_l) keeps them with probability p_j = max_l Y_jl / (t·C_l), all lanes
    /// together, and they are then weighted by 1/p_j, so each lane's E[c'] = c. A lane's term
    /// is kept at least as often as a decision for that lane alone would keep it, so no lane's
    /// variance exceeds per-lane culling's, and an octet with one dominant lane (a VPL in a
    /// crease) does not starve the others, as a threshold on the octet's sum would. Deciding for
    /// the row keeps a kept VPL's shadow rays one coherent packet from the 8 neighbouring
    /// receivers (per-lane decisions scattered them over packets of mixed VPLs, and Embree's
    /// time per ray rose with it; docs/performance.md, "Fifth round"). Relative to C_l, the
    /// image does not change with the scene's units or the lights' power. The weak rows decide
    /// by systematic sampling: with P_j the sum of the weak rows' p up to and including row j,
    /// row j is kept when an integer lies in (P_{j−1} + u, P_j + u], u uniform, which has
    /// probability p_j (p_j < 1), and the number kept is ⌊P + u⌋, never more than ⌊P + 1⌋.
    /// (Against the golden-ratio decisions u_j = frac(u + j·φ⁻¹) used before, with the same
    /// rows traced on average, the Cornell box's seed variance fell 3 %: docs/performance.md,
    /// "Ninth round".) That count times the largest c/p of each lane bounds what the kept
    /// weak rows can give it (`weak_bound`, for [`ContributionTable::sums`]). A row with a live
    /// term that is non-finite or of luminance 0 (underflow), or at a lane whose sum is not
    /// finite, is always traced.
    #[inline(always)]
    pub fn cull(&mut self, t: f32, u: f32) {
        // Lane-parallel (the AVX2 build runs each row 8 wide); plain loops and selects, because
        // an iterator adapter's `fold` can stay out of line, outside the AVX2 code, and a
        // short-circuit `&&` is a branch per lane. Each row's luminance is computed once.
        // Written by index, then cut to length: a `push` in the decision loop kept the
        // compiler from running its lane loops 8 wide.
        self.traced.resize(self.live.len(), (0, 0, false));
        // C_l, from the rows' luminances (0 where a lane is not live: neither weak nor strong
        // below).
        let mut threshold = [0.0f32; 8];
        for y in &self.luminance {
            for l in 0..8 {
                threshold[l] += y[l];
            }
        }
        for th in &mut threshold {
            *th = if th.is_finite() { *th * t } else { 0.0 };
        }
        // 1/(t·C_l): finite wherever a term is weak (0 < Y < t·C_l).
        let inverse: [f32; 8] = std::array::from_fn(|l| 1.0 / threshold[l]);
        let rows = Rows {
            live: &mut self.live,
            value: &mut self.value,
            luminance: &self.luminance,
        };
        let roulette = Roulette::new(&mut self.traced, u);
        #[cfg(target_arch = "x86_64")]
        let decided = if Avx2::detect().is_some() {
            // SAFETY: `Avx2::detect` has checked that the CPU has AVX2.
            #[allow(unsafe_code)]
            unsafe {
                avx2::decide(rows, roulette, &inverse)
            }
        } else {
            decide(rows, roulette, &inverse)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let decided = decide(rows, roulette, &inverse);
        let Decided {
            traced,
            weak_sum,
            largest,
            cumulative,
        } = decided;
        self.traced.truncate(traced);
        self.weak_sum = weak_sum;
        // ⌊P + u⌋ ≤ ⌊P + 1⌋ rows kept, also in floating point (u < 1 and rounding is
        // monotone), each giving a lane at most its largest c/p.
        let kept = (cumulative + 1.0).floor();
        self.weak_bound = largest.map(|channel| channel.map(|m| m * kept));
    }
}

/// The rows of a [`ContributionTable`] that culling's decisions read and write.
pub(super) struct Rows<'a> {
    pub live: &'a mut [LaneMask],
    pub value: &'a mut [[[f32; 8]; 3]],
    pub luminance: &'a [[f32; 8]],
}

impl<'a> Rows<'a> {
    /// Each row's index, live lanes, values and luminances.
    #[inline(always)]
    pub fn each(
        self,
    ) -> impl Iterator<Item = (u32, &'a mut LaneMask, &'a mut [[f32; 8]; 3], &'a [f32; 8])> {
        self.live
            .iter_mut()
            .zip(self.value.iter_mut())
            .zip(self.luminance)
            .enumerate()
            .map(|(j, ((live, value), y))| (j as u32, live, value, y))
    }
}

/// Culling's record of the rows to trace and of P, the sum of the weak rows' p: what both forms
/// of the decisions share.
pub(super) struct Roulette<'a> {
    /// As long as the rows: the traced rows are written from the start.
    rows: &'a mut [(u32, u8, bool)],
    traced: usize,
    cumulative: f32,
    u: f32,
}

impl<'a> Roulette<'a> {
    pub fn new(rows: &'a mut [(u32, u8, bool)], u: f32) -> Self {
        Roulette {
            rows,
            traced: 0,
            cumulative: 0.0,
            u,
        }
    }

    /// Row `j`, live lanes `bits`, is strong: traced.
    #[inline(always)]
    pub fn strong(&mut self, j: u32, bits: u8) {
        self.rows[self.traced] = (j, bits, false);
        self.traced += 1;
    }

    /// Row `j` is weak, of probability `p`: kept (recorded, and true) where ⌊P + u⌋ steps as p
    /// joins P, systematic sampling over the rows in order.
    #[inline(always)]
    pub fn weak(&mut self, j: u32, bits: u8, p: f32) -> bool {
        let before = (self.cumulative + self.u).floor();
        self.cumulative += p;
        let kept = (self.cumulative + self.u).floor() > before;
        if kept {
            self.rows[self.traced] = (j, bits, true);
            self.traced += 1;
        }
        kept
    }

    /// With the weak rows' sums W_l and largest c/p.
    #[inline(always)]
    pub fn decided(self, weak_sum: [[f32; 8]; 3], largest: [[f32; 8]; 3]) -> Decided {
        Decided {
            traced: self.traced,
            weak_sum,
            largest,
            cumulative: self.cumulative,
        }
    }
}

/// What [`ContributionTable::cull`]'s decisions leave besides the rows.
pub(super) struct Decided {
    /// Rows traced (the first entries of the [`Roulette`]'s rows).
    pub traced: usize,
    /// W_l by channel and lane.
    pub weak_sum: [[f32; 8]; 3],
    /// The largest c/p of each lane and channel over the weak rows.
    pub largest: [[f32; 8]; 3],
    /// P, the sum of the weak rows' p.
    pub cumulative: f32,
}

/// Culling's decisions, a row at a time (see [`ContributionTable::cull`]), given 1/(t·C_l) by
/// lane (`inverse`) and the culling number `u`: the portable form, and the reference for
/// [`avx2::decide`], which gives bitwise the same.
#[inline(always)]
pub(super) fn decide(rows: Rows<'_>, mut roulette: Roulette<'_>, inverse: &[f32; 8]) -> Decided {
    let mut weak_sum = [[0.0f32; 8]; 3];
    // The largest c/p of each lane and channel over the weak rows.
    let mut largest = [[0.0f32; 8]; 3];
    for (j, live, value, y) in rows.each() {
        let live_bits = lane_mask(live);
        if live_bits == 0 {
            continue; // nothing to trace (a quarter of the Cornell box's rows)
        }
        // q_l = Y/(t·C_l) at a live lane with Y > 0 (∞ where C_l is 0 or not finite), ∞ at
        // a live lane whose Y is not a positive number, 0 at a lane without a term: the row
        // is weak exactly when every q is below 1, and then p is the largest. (Selects over
        // the 8 lanes, so the row runs 8 wide; a bit per lane in a loop ran a lane at a
        // time. The live mask is applied to the bits: a select on `live[l]` was compiled as
        // a branch per lane around the product, docs/performance.md, "Seventh round".) No q
        // is a NaN: Y > 0 excludes one, and 1/(t·C_l) is positive or +∞.
        let mut q = [0.0f32; 8];
        for l in 0..8 {
            let weak = if y[l] > 0.0 {
                y[l] * inverse[l]
            } else {
                f32::INFINITY
            };
            q[l] = f32::from_bits(weak.to_bits() & live[l]);
        }
        let p = max8(q);
        if !(p < 1.0) {
            roulette.strong(j, live_bits);
            continue;
        }
        let scale = 1.0 / p;
        // The live mask on the bits, as for q: a lane without a term may hold a NaN, and a
        // select on a lane's liveness ran this loop a lane at a time, with a branch per lane
        // (docs/performance.md, "Ninth round").
        for k in 0..3 {
            for l in 0..8 {
                let c = f32::from_bits(value[k][l].to_bits() & live[l]);
                weak_sum[k][l] += c;
                let weighted = c * scale;
                largest[k][l] = if weighted > largest[k][l] {
                    weighted
                } else {
                    largest[k][l]
                };
            }
        }
        if roulette.weak(j, live_bits, p) {
            for channel in value.iter_mut() {
                for c in channel.iter_mut() {
                    *c *= scale;
                }
            }
        } else {
            *live = [0; 8];
        }
    }
    roulette.decided(weak_sum, largest)
}
