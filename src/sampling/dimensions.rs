//! The dimension budget: which sampler dimension feeds which decision.
//!
//! Every random decision reads a fixed dimension, whatever branch was taken before it, so a value
//! depends only on (pixel, sample index, dimension, seed). Each bounce reads its whole block.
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

/// First dimension of camera-path bounce `k`.
pub const fn bounce(k: u32) -> u32 {
    BOUNCE_BASE + k * PER_BOUNCE
}
