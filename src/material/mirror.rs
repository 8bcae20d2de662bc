//! Perfect specular reflection tinted by `Ks`: `f_s = Ks · δ(wi − R(wo)) / |cos θi|`, with
//! `R(wo) = (−x, −y, z)` in the local frame.
//!
//! A delta lobe: `eval` and `pdf` are zero (no direction is hit by chance); `sample` returns
//! the mirror direction with probability 1 and weight `Ks`. Two-sided. No Fresnel term: `illum
//! 3`/`5` in MTL means an ideal tinted mirror (metals' angular variation is left out deliberately).

use super::{reflect_local, BsdfSample};
use glam::Vec3;

/// Ideal mirror.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mirror {
    /// Reflectance per channel (`Ks`).
    pub tint: Vec3,
}

impl Mirror {
    /// Mirror of reflectance `tint`.
    pub fn new(tint: Vec3) -> Self {
        Mirror { tint }
    }

    /// The mirror direction, with weight `Ks` and (discrete) probability 1.
    pub fn sample(&self, wo: Vec3) -> BsdfSample {
        BsdfSample {
            wi: reflect_local(wo),
            weight: self.tint,
            pdf: 1.0,
            delta: true,
        }
    }
}
