//! One VPL against the 8 receivers of a gather, lane-parallel.
//!
//! The common VPL contribution, a VPL that radiates uniformly over its lit side (diffuse surface
//! or area emitter, [`crate::vpl::Vpl::uniform`]) seen by a diffuse receiver y, is
//!
//!   c = (u ρ_y/π) · min{G, b},  G = |cos θ_x| |cos θ_y| / ‖x − y‖²,  u = α f_x (or α L_e),
//!
//! nonzero only where y sees x from the side it is seen from and x lights y's side. Here it is
//! computed for all lanes at once, structure of arrays, with no branch: every lane runs the same
//! arithmetic and a mask says which contributions exist. The operations and their order are
//! those of the scalar `InstantRadiosity::unoccluded_contribution` (glam's dot product is
//! ((x·x' + y·y') + z·z'), f32::min keeps the non-NaN operand), so a lane's value is bitwise the
//! scalar one; the loops are plain enough for the compiler to vectorise in the AVX2 build
//! ([`crate::simd`]).

use crate::material::luminance;
use crate::vpl::{Vpl, VplKind};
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
    /// The lane holds a diffuse receiver whose ρ/π contributes: computed here.
    pub active: [bool; 8],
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
            a[0][l] = v.x;
            a[1][l] = v.y;
            a[2][l] = v.z;
        }
        self.side[l] = side;
        self.wo_z[l] = wo_z;
        self.active[l] = true;
    }
}

/// What of a uniformly radiating VPL the lanes need.
#[derive(Clone, Copy, Debug)]
pub(super) struct UniformVpl {
    /// Position x.
    pub p: Vec3,
    /// Shading normal (the cosine at x).
    pub n: Vec3,
    /// Geometric normal.
    pub ng: Vec3,
    /// For a surface VPL, (wi · n_g, wi · n): the side the light arrived on; `None` for an
    /// area emitter, which lights the side of its normal.
    pub arrived: Option<(f32, f32)>,
    /// α times what it radiates.
    pub radiated: Vec3,
}

impl UniformVpl {
    /// `vpl`'s, when it radiates uniformly.
    pub fn of(vpl: &Vpl) -> Option<Self> {
        Some(UniformVpl {
            p: vpl.p,
            n: vpl.frame.n,
            ng: vpl.ng,
            arrived: match vpl.kind {
                VplKind::Surface { wi, .. } => Some((wi.dot(vpl.ng), wi.dot(vpl.frame.n))),
                VplKind::Emitter { .. } => None,
            },
            radiated: vpl.uniform?,
        })
    }
}

/// The contributions c of `vpl` to the active lanes of `r`, bound `b`: `mask[l]` when lane l's
/// contribution exists and is worth a shadow ray (see [`super::contributes`]).
#[inline(always)]
pub(super) fn uniform_contributions(
    vpl: &UniformVpl,
    r: &ReceiverLanes,
    b: f32,
) -> ([bool; 8], [[f32; 8]; 3]) {
    let mut mask = [false; 8];
    let mut value = [[0.0f32; 8]; 3];
    let (wi_ng, wi_n) = vpl.arrived.unwrap_or((1.0, 1.0));
    let surface = vpl.arrived.is_some();
    for l in 0..8 {
        let dx = vpl.p.x - r.p[0][l];
        let dy = vpl.p.y - r.p[1][l];
        let dz = vpl.p.z - r.p[2][l];
        let d2 = dx * dx + dy * dy + dz * dz;
        let s = d2.sqrt();
        let (wx, wy, wz) = (dx / s, dy / s, dz / s);
        // y reflects only on the side it is seen from.
        let seen_side = !((wx * r.ng[0][l] + wy * r.ng[1][l] + wz * r.ng[2][l]) * r.side[l] <= 0.0);
        let cos_y = wx * r.ns[0][l] + wy * r.ns[1][l] + wz * r.ns[2][l];
        let (vx, vy, vz) = (-wx, -wy, -wz);
        let cos_x = vx * vpl.n.x + vy * vpl.n.y + vz * vpl.n.z;
        // x lights only the side its light arrived on (an emitter: its front).
        let lit_side = if surface {
            !((vx * vpl.ng.x + vy * vpl.ng.y + vz * vpl.ng.z) * wi_ng <= 0.0 || cos_x * wi_n <= 0.0)
        } else {
            !(cos_x <= 0.0)
        };
        let reflects = cos_y * r.wo_z[l] > 0.0;
        let g = (cos_x.abs() * cos_y.abs() / d2).min(b);
        let c = [
            vpl.radiated.x * r.albedo[0][l] * g,
            vpl.radiated.y * r.albedo[1][l] * g,
            vpl.radiated.z * r.albedo[2][l] * g,
        ];
        let finite = c[0].is_finite() && c[1].is_finite() && c[2].is_finite();
        let max = if c[0] > if c[1] > c[2] { c[1] } else { c[2] } {
            c[0]
        } else if c[1] > c[2] {
            c[1]
        } else {
            c[2]
        };
        let contributes = !finite || max > 0.0;
        mask[l] = r.active[l] && d2 > 0.0 && seen_side && lit_side && reflects && contributes;
        for k in 0..3 {
            value[k][l] = c[k];
        }
    }
    (mask, value)
}

/// The unoccluded VPL contributions of one gather: a row per VPL of the subset, in subset
/// order, and in each row a lane per receiver, structure of arrays. A receiver sums its row
/// entries in row order, whatever packets their shadow rays share.
#[derive(Debug, Default)]
pub(super) struct ContributionTable {
    /// c = L_j f min{G, b} by row, channel and lane (divided by p where culling kept it).
    pub value: Vec<[[f32; 8]; 3]>,
    /// By row and lane: c exists and waits for its shadow ray.
    pub live: Vec<[bool; 8]>,
}

impl ContributionTable {
    /// No rows (the buffers stay allocated).
    pub fn clear(&mut self) {
        self.value.clear();
        self.live.clear();
    }

    /// Appends the row of one VPL.
    #[inline(always)]
    pub fn push(&mut self, live: [bool; 8], value: [[f32; 8]; 3]) {
        self.live.push(live);
        self.value.push(value);
    }

    /// Row `j`'s contribution to lane `l`.
    #[inline(always)]
    pub fn get(&self, j: usize, l: usize) -> Vec3 {
        let v = &self.value[j];
        Vec3::new(v[0][l], v[1][l], v[2][l])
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
    /// image does not change with the scene's units or the lights' power. The k-th weak row
    /// decides by u_k = frac(u + k·φ⁻¹), u uniform: each u_k is uniform, and together they are
    /// stratified. A row with a live term that is non-finite or of luminance 0 (underflow), or
    /// at a lane whose sum is not finite, is always traced.
    #[inline(always)]
    pub fn cull(&mut self, t: f32, u: f32) {
        const GOLDEN: f32 = 0.618_034;
        // Lane-parallel (the AVX2 build runs each row 8 wide); plain loops, because an
        // iterator adapter's `fold` can stay out of line, outside the AVX2 code.
        let lane_luminance = |value: &[[f32; 8]; 3]| -> [f32; 8] {
            std::array::from_fn(|l| luminance(Vec3::new(value[0][l], value[1][l], value[2][l])))
        };
        let mut threshold = [0.0f32; 8];
        for (live, value) in self.live.iter().zip(&self.value) {
            let y = lane_luminance(value);
            for l in 0..8 {
                // A select, not a product: a lane without a contribution may hold a NaN.
                threshold[l] += if live[l] { y[l] } else { 0.0 };
            }
        }
        for th in &mut threshold {
            *th = if th.is_finite() { *th * t } else { 0.0 };
        }
        let mut k = 0u32;
        for (live, value) in self.live.iter_mut().zip(&mut self.value) {
            let y = lane_luminance(value);
            let mut strong = false;
            let mut p = 0.0f32;
            for l in 0..8 {
                let weak = y[l] > 0.0 && y[l] < threshold[l];
                strong |= live[l] & !weak;
                let q = y[l] / threshold[l];
                p = if live[l] & weak && q > p { q } else { p };
            }
            if strong || !live.contains(&true) {
                continue;
            }
            let u_k = (u + k as f32 * GOLDEN).fract();
            k += 1;
            if u_k < p {
                for channel in value.iter_mut() {
                    for c in channel.iter_mut() {
                        *c /= p;
                    }
                }
            } else {
                *live = [false; 8];
            }
        }
    }
}
