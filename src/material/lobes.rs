//! Connectable and chain lobes: the split of a BSDF that instant radiosity needs.
//!
//! A connection (a shadow ray between a VPL and a receiver, or from a light-path vertex to the
//! camera) evaluates the BSDF at both of its ends; a lobe that is a Dirac delta cannot be
//! evaluated there at all, and a near-specular lobe can, but its needle makes the estimate
//! heavy-tailed: a VPL sum over a Phong-1e4 wall is a sum of rare huge terms. So every BSDF is
//! split into
//!
//!   f = f_c + f_n,
//!
//! `f_c` the **connectable** lobes (Lambertian, Phong below the threshold exponent) and `f_n` the
//! **chain** lobes (mirror, glass, and Phong lobes of exponent ≥ [`LobeSplit::near_specular`]).
//! Connections use `f_c` only; paths through a chain lobe are sampled (the BSDF chooses the
//! direction), as mirror and glass always were. Expanding f = f_c + f_n at every vertex splits the
//! path integral into a sum over lobe assignments, each estimated by the strategies that can make
//! it, so nothing is lost and nothing counted twice.
//!
//! Sampling draws one lobe (with the BSDF's own lobe-selection probabilities) and returns the
//! one-lobe estimate `f_lobe |cos θ| / (P_lobe p_lobe)`, tagged with the lobe's kind: for a
//! near-specular Phong lobe that weight is `Ks (n+2)/(n+1) cos θ / P_s`, bounded by Ks·1.5/P_s
//! whatever the exponent — the needle is sampled exactly, never evaluated at a random direction.
//!
//! Decision (measured at equal time, `scripts/ir-tuning`, `docs/instant-radiosity/suite/tuning.md`):
//! the threshold exponent is [`DEFAULT_NEAR_SPECULAR_EXPONENT`] = 100. A Phong-500 floor has a
//! third less error as a chain lobe than connected to VPLs; an Ns-200 floor is 6 % better
//! connected (within the noise of one run); exponent 20 as a chain lobe loses.

use super::{reflection_configuration, Bsdf, TransportMode};
use crate::sampling::warp::{square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// Phong exponents at and above this are chain lobes by default.
pub const DEFAULT_NEAR_SPECULAR_EXPONENT: f32 = 100.0;

/// Which lobes are connectable (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LobeSplit {
    /// Phong lobes of this exponent and above are chain lobes (∞: only delta lobes are).
    pub near_specular: f32,
}

impl Default for LobeSplit {
    fn default() -> Self {
        LobeSplit {
            near_specular: DEFAULT_NEAR_SPECULAR_EXPONENT,
        }
    }
}

/// One direction drawn from one lobe.
#[derive(Clone, Copy, Debug)]
pub struct LobeSample {
    /// Local direction, unit length.
    pub wi: Vec3,
    /// `f_lobe |cos θi| / (P_lobe p_lobe)` (for a delta lobe its throughput over its selection
    /// probability).
    pub weight: Vec3,
    /// True for a chain lobe (delta or near-specular), false for a connectable one.
    pub chain: bool,
}

impl LobeSplit {
    /// True when `bsdf`'s Phong lobe (if any) is a chain lobe.
    fn phong_is_chain(&self, bsdf: &Bsdf) -> bool {
        matches!(bsdf, Bsdf::Glossy(g) if g.exponent >= self.near_specular && g.ks.max_element() > 0.0)
    }

    /// True when `bsdf` has a connectable lobe that reflects anything (a VPL can sit there, a
    /// VPL sum can be gathered there).
    pub fn has_connectable(&self, bsdf: &Bsdf) -> bool {
        match bsdf {
            Bsdf::Diffuse(_) => true,
            Bsdf::Glossy(g) => !self.phong_is_chain(bsdf) || g.kd.max_element() > 0.0,
            Bsdf::Mirror(_) | Bsdf::Dielectric(_) => false,
        }
    }

    /// True when `bsdf` has a chain lobe.
    pub fn has_chain(&self, bsdf: &Bsdf) -> bool {
        bsdf.has_delta() || self.phong_is_chain(bsdf)
    }

    /// `f_c(wo, wi)`: the connectable lobes only.
    pub fn eval_connectable(&self, bsdf: &Bsdf, wo: Vec3, wi: Vec3) -> Vec3 {
        match bsdf {
            Bsdf::Glossy(g) if self.phong_is_chain(bsdf) => {
                match reflection_configuration(wo, wi) {
                    Some(_) => g.kd * FRAC_1_PI,
                    None => Vec3::ZERO,
                }
            }
            _ => bsdf.eval(wo, wi, TransportMode::Radiance),
        }
    }

    /// The connectable part f_c when it is the same constant for every pair of directions on
    /// one side of the surface (Lambertian ρ/π, or a Phong surface whose glossy lobe is a chain
    /// lobe: k_d/π), else `None`. [`LobeSplit::eval_connectable`] returns exactly this value in
    /// the reflection configuration and 0 otherwise.
    pub fn uniform_connectable(&self, bsdf: &Bsdf) -> Option<Vec3> {
        match bsdf {
            Bsdf::Diffuse(d) => Some(d.albedo * FRAC_1_PI),
            Bsdf::Glossy(g) if self.phong_is_chain(bsdf) => Some(g.kd * FRAC_1_PI),
            _ => None,
        }
    }

    /// The connectable part f_c = ρ/π + k_s (n+2)/(2π) cos^n α of a Phong `bsdf` whose glossy
    /// lobe is connectable, in the terms [`super::Glossy::eval`] computes it with, n split into
    /// ⌊n⌋ and n − ⌊n⌋: the form the gather computes for 8 receivers at once. `None` for any
    /// other BSDF (or an exponent above the loaders' limit).
    pub fn connectable_phong(&self, bsdf: &Bsdf) -> Option<PhongLobe> {
        match bsdf {
            Bsdf::Glossy(g) if !self.phong_is_chain(bsdf) => Some(PhongLobe {
                kd_pi: g.kd * FRAC_1_PI,
                ks: g.ks,
                scale: g.lobe_scale(),
                exponent: g.split_exponent()?,
            }),
            _ => None,
        }
    }

    /// Solid-angle density with which [`LobeSplit::sample`] returns `wi` from a connectable lobe,
    /// lobe selection included.
    pub fn pdf_connectable(&self, bsdf: &Bsdf, wo: Vec3, wi: Vec3) -> f32 {
        match bsdf {
            Bsdf::Glossy(g) if self.phong_is_chain(bsdf) => {
                match reflection_configuration(wo, wi) {
                    Some((_, wi)) => g.diffuse_probability() * square_to_cosine_hemisphere_pdf(wi),
                    None => 0.0,
                }
            }
            _ => bsdf.pdf(wo, wi),
        }
    }

    /// One lobe, then one direction from it; `None` when the drawn direction does not exist.
    /// Always inlined: `ir`'s camera paths call it from AVX2 code, and out of line it ran its
    /// baseline x86-64 build (2 % of `ir`'s time in perf).
    #[inline(always)]
    pub fn sample(
        &self,
        bsdf: &Bsdf,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<LobeSample> {
        let Bsdf::Glossy(g) = bsdf else {
            return bsdf.sample(wo, u_lobe, u, mode).map(|s| LobeSample {
                wi: s.wi,
                weight: s.weight,
                chain: s.delta,
            });
        };
        if !self.phong_is_chain(bsdf) {
            return bsdf.sample(wo, u_lobe, u, mode).map(|s| LobeSample {
                wi: s.wi,
                weight: s.weight,
                chain: false,
            });
        }
        if !(wo.z != 0.0 && wo.is_finite()) {
            return None;
        }
        let side = wo.z.signum();
        let p_d = g.diffuse_probability();
        let (wi_up, weight, chain) = if u_lobe < p_d {
            // Lambertian: (Kd/π) cos / (P_d cos/π).
            (square_to_cosine_hemisphere(u), g.kd / p_d, false)
        } else {
            // Phong: Ks (n+2)/(2π) cos^n α cos θ / ((1 − P_d) (n+1)/(2π) cos^n α).
            let wo_up = Vec3::new(wo.x, wo.y, wo.z.abs());
            let wi = g.sample_phong_lobe(wo_up, u).normalize();
            let n = g.exponent;
            let scale = (n + 2.0) / (n + 1.0) * wi.z / (1.0 - p_d);
            (wi, g.ks * scale, true)
        };
        if wi_up.z.is_nan() || wi_up.z <= 0.0 || !weight.is_finite() {
            return None;
        }
        Some(LobeSample {
            wi: Vec3::new(wi_up.x, wi_up.y, side * wi_up.z),
            weight,
            chain,
        })
    }
}

/// A connectable Phong lobe as [`LobeSplit::connectable_phong`] gives it:
/// f_c = `kd_pi` + `ks` · (`scale` · cos^`exponent` α) as f32.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhongLobe {
    /// ρ/π = k_d/π.
    pub kd_pi: Vec3,
    /// k_s.
    pub ks: Vec3,
    /// (n+2)/(2π).
    pub scale: f64,
    /// ⌊n⌋ and n − ⌊n⌋.
    pub exponent: (u32, f64),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{Diffuse, Glossy, Mirror};
    use crate::sampling::{Sampler, SamplerKind};

    /// The one-lobe estimator integrates f|cos| like the mixture: E[weight · g(wi)] = ∫ f g |cos|
    /// for a smooth g, split into its connectable and chain parts, and the connectable part alone
    /// is what `eval_connectable` integrates.
    #[test]
    fn split_sampling_integrates_both_parts_of_the_bsdf() {
        let split = LobeSplit {
            near_specular: 50.0,
        };
        let g = Bsdf::Glossy(Glossy::new(Vec3::splat(0.3), Vec3::splat(0.6), 400.0));
        let wo = Vec3::new(0.3, -0.2, 0.93).normalize();
        let sampler = Sampler::new(SamplerKind::Sobol, 7, (1, 1));
        let n = 1 << 16;
        let (mut chain, mut conn, mut conn_pdf_check) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..n {
            let mut s = sampler.light_path(i);
            let (ul, u) = (s.next_1d(), s.next_2d());
            if let Some(ls) = split.sample(&g, wo, ul, u, TransportMode::Radiance) {
                if ls.chain {
                    chain += ls.weight.x as f64;
                } else {
                    conn += ls.weight.x as f64;
                    // f_c cos / pdf_c is the weight of a connectable sample.
                    let f = split.eval_connectable(&g, wo, ls.wi).x * ls.wi.z.abs();
                    let p = split.pdf_connectable(&g, wo, ls.wi);
                    conn_pdf_check += (f / p) as f64;
                }
            }
        }
        let (chain, conn, check) = (chain / n as f64, conn / n as f64, conn_pdf_check / n as f64);
        // Lambertian albedo 0.3; the Phong lobe's directional albedo at this wo (below 0.6).
        assert!((conn - 0.3).abs() < 3e-3, "connectable {conn}");
        assert!((check - 0.3).abs() < 3e-3, "f_c/pdf_c {check}");
        assert!(chain > 0.5 && chain < 0.6, "chain {chain}");
        // The full mixture's albedo is the sum.
        let mut full = 0.0f64;
        for i in 0..n {
            let mut s = sampler.light_path(i);
            let (ul, u) = (s.next_1d(), s.next_2d());
            if let Some(bs) = g.sample(wo, ul, u, TransportMode::Radiance) {
                full += bs.weight.x as f64;
            }
        }
        full /= n as f64;
        assert!(
            (full - (chain + conn)).abs() < 5e-3,
            "mixture {full} vs {}",
            chain + conn
        );
    }

    #[test]
    fn classification() {
        let split = LobeSplit::default();
        let diffuse = Bsdf::Diffuse(Diffuse::new(Vec3::splat(0.5)));
        let broad = Bsdf::Glossy(Glossy::new(Vec3::splat(0.3), Vec3::splat(0.3), 20.0));
        let sharp = Bsdf::Glossy(Glossy::new(Vec3::splat(0.3), Vec3::splat(0.3), 1e4));
        let pure = Bsdf::Glossy(Glossy::new(Vec3::ZERO, Vec3::splat(0.9), 1e4));
        let mirror = Bsdf::Mirror(Mirror::new(Vec3::ONE));
        assert!(split.has_connectable(&diffuse) && !split.has_chain(&diffuse));
        assert!(split.has_connectable(&broad) && !split.has_chain(&broad));
        assert!(split.has_connectable(&sharp) && split.has_chain(&sharp));
        assert!(!split.has_connectable(&pure) && split.has_chain(&pure));
        assert!(!split.has_connectable(&mirror) && split.has_chain(&mirror));
        let wo = Vec3::new(0.0, 0.6, 0.8);
        let wi = Vec3::new(0.0, -0.6, 0.8);
        assert_eq!(
            split.eval_connectable(&sharp, wo, wi),
            Vec3::splat(0.3 * FRAC_1_PI)
        );
        assert_eq!(
            split.eval_connectable(&broad, wo, wi),
            broad.eval(wo, wi, TransportMode::Radiance)
        );
    }
}
