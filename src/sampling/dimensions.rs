//! The dimension budget: which sampler dimension feeds which decision.
//!
//! Every random decision reads a fixed dimension, whatever branch was taken before it, so a value
//! depends only on (pixel, sample index, dimension, seed). A decision seeks its own dimension, so a
//! vertex may leave the values it does not use undrawn (the path tracer does) without shifting any
//! other.
//!
//! | dimensions                         | camera path (per pixel sample)                    |
//! |------------------------------------|---------------------------------------------------|
//! | `FILM` = 0, 1                      | position inside the pixel (box filter)            |
//! | `bounce(k) + LIGHT_CHOICE`         | which light for next-event estimation at vertex k |
//! | `bounce(k) + LIGHT_POSITION` (2)   | point on that light                               |
//! | `bounce(k) + BSDF_LOBE`            | lobe choice of the BSDF at vertex k               |
//! | `bounce(k) + BSDF_DIRECTION` (2)   | direction sampled from that lobe                  |
//! | `bounce(k) + ROULETTE`             | Russian roulette after vertex k                   |
//!
//! with `bounce(k) = BOUNCE_BASE + k·PER_BOUNCE`. Camera vertex k = 0 is the first hit.
//! Offset 7 of each block is spare. Light paths (VPL generation) number their own dimensions from
//! 0 in the stream of [`super::Sampler::light_path`].
//!
//! How the kinds use the table (see each generator's module doc):
//!
//! | kind       | film (0, 1)                         | bounce blocks                                          |
//! |------------|-------------------------------------|--------------------------------------------------------|
//! | `random`   | PCG32 outputs 0, 1                  | PCG32 output d                                         |
//! | `jittered` | n_x × n_y strata                    | 2-D pairs ([`pair_start`]) in n strata, 1-D decisions in n intervals, for k < 4; random above |
//! | `halton`   | `(Φ_2, Φ_3)` of the pixel's index   | base = d-th prime (to 1024 dimensions), hashed above   |
//! | `sobol`    | Sobol' dims 0, 1: a (0, 2)-sequence | Sobol' dim d for d < `bounce(7)`; above, 4-D padded tuples aligned to the blocks, pair first |
//! | `lattice`  | Korobov components a^0, a^1         | component a^d; consecutive pairs are all the (1, a) lattice |
//!
//! Put the dimensions that matter most first: low dimensions are the best stratified by every kind.

/// Light paths (VPL generation) have their own stream, numbered from 0:
///
/// | dimensions                           | light path p                                   |
/// |--------------------------------------|------------------------------------------------|
/// | `LIGHT_PATH_DIRECTION` = 0, 1        | emission direction                             |
/// | `LIGHT_PATH_CHOICE` = 2              | which emitter (by power)                       |
/// | `LIGHT_PATH_POSITION` = 3, 4         | point on the emitter                           |
/// | `light_bounce(k) + LIGHT_LOBE`       | lobe choice at light-path surface vertex k     |
/// | `light_bounce(k) + LIGHT_DIRECTION`  | scattered direction (2)                        |
/// | `light_bounce(k) + LIGHT_ROULETTE`   | Russian roulette after vertex k                |
///
/// The emission direction comes first, on the best-stratified pair (Sobol' 0, 1 is a
/// (0, 2)-sequence): it decides where the first-bounce VPLs land, and the indirect light they
/// carry is most of instant radiosity's noise. Measured (`scripts/ir-efficiency`, Cornell box
/// 256², docs/performance.md "Third round"): against direction on 3, 4 and the emitter choice on
/// 0, the seed variance fell by 16 % at 8 passes and 19 % at 32, for the same rays.
pub const LIGHT_PATH_DIRECTION: u32 = 0;
/// Which emitter (by power).
pub const LIGHT_PATH_CHOICE: u32 = 2;
/// First of the two dimensions of the point on the emitter.
pub const LIGHT_PATH_POSITION: u32 = 3;
/// First dimension of the light-path bounce blocks.
pub const LIGHT_BOUNCE_BASE: u32 = 5;
/// Dimensions per light-path bounce.
pub const LIGHT_PER_BOUNCE: u32 = 4;
/// Offset of the lobe choice in a light-path bounce block.
pub const LIGHT_LOBE: u32 = 0;
/// Offset of the 2-D direction in a light-path bounce block.
pub const LIGHT_DIRECTION: u32 = 1;
/// Offset of the Russian roulette decision in a light-path bounce block.
pub const LIGHT_ROULETTE: u32 = 3;

/// First dimension of light-path bounce `k` (k = 0: the first surface hit).
pub const fn light_bounce(k: u32) -> u32 {
    LIGHT_BOUNCE_BASE + k * LIGHT_PER_BOUNCE
}

/// First of the two film dimensions.
pub const FILM: u32 = 0;
/// First dimension of the per-bounce blocks.
pub const BOUNCE_BASE: u32 = 2;
/// Dimensions per camera-path bounce.
pub const PER_BOUNCE: u32 = 8;

/// Offset of the light choice in a bounce block.
pub const LIGHT_CHOICE: u32 = 0;
/// Offset of the 2-D light position in a bounce block.
pub const LIGHT_POSITION: u32 = 1;
/// Offset of the lobe choice in a bounce block.
pub const BSDF_LOBE: u32 = 3;
/// Offset of the 2-D BSDF direction in a bounce block.
pub const BSDF_DIRECTION: u32 = 4;
/// Offset of the Russian roulette decision in a bounce block.
pub const ROULETTE: u32 = 6;
/// Offset of the shadow-ray culling number in a bounce block (instant radiosity's gather, drawn
/// by the octet's first gathering lane; the path tracer leaves it unused, as instant radiosity leaves the light choice and position).
pub const SHADOW_CULL: u32 = 7;

/// First dimension of camera-path bounce `k`.
pub const fn bounce(k: u32) -> u32 {
    BOUNCE_BASE + k * PER_BOUNCE
}

/// First dimension of the 2-D pair that dimension `d` belongs to (film position, light position,
/// BSDF direction), or `None` for a 1-D decision. Generators that stratify pairs jointly
/// (jittered, padded Sobol' tuples) read the pairing from here.
pub const fn pair_start(d: u32) -> Option<u32> {
    if d < BOUNCE_BASE {
        return if d.wrapping_sub(FILM) < 2 {
            Some(FILM)
        } else {
            None
        };
    }
    let offset = (d - BOUNCE_BASE) % PER_BOUNCE;
    let block = d - offset;
    if offset == LIGHT_POSITION || offset == LIGHT_POSITION + 1 {
        Some(block + LIGHT_POSITION)
    } else if offset == BSDF_DIRECTION || offset == BSDF_DIRECTION + 1 {
        Some(block + BSDF_DIRECTION)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_the_film_light_position_and_bsdf_direction() {
        assert_eq!(pair_start(0), Some(0));
        assert_eq!(pair_start(1), Some(0));
        for k in [0u32, 1, 7, 30] {
            let b = bounce(k);
            assert_eq!(pair_start(b + LIGHT_CHOICE), None);
            assert_eq!(pair_start(b + LIGHT_POSITION), Some(b + LIGHT_POSITION));
            assert_eq!(pair_start(b + LIGHT_POSITION + 1), Some(b + LIGHT_POSITION));
            assert_eq!(pair_start(b + BSDF_LOBE), None);
            assert_eq!(pair_start(b + BSDF_DIRECTION + 1), Some(b + BSDF_DIRECTION));
            assert_eq!(pair_start(b + ROULETTE), None);
        }
    }
}
