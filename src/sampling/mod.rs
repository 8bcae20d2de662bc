//! The sampling layer: every random decision of every integrator is drawn here.
//!
//! Contract: a [`SampleStream`] is opened for one (pixel, sample index) or one light path index; it
//! yields values in [0, 1) (never 1.0) by dimension, and [`SampleStream::seek`] moves to a dimension
//! named in [`dimensions`]. A value depends only on (pixel or path index, sample index, dimension,
//! seed, sampler kind, film resolution): never on thread scheduling, so renders are bitwise
//! reproducible for any thread count.

pub mod dimensions;
mod distribution;
pub mod warp;

pub use distribution::Distribution1D;

use glam::Vec2;

/// Which point set feeds the integrators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum SamplerKind {
    /// Independent pseudo-random numbers.
    #[default]
    Random,
}

impl SamplerKind {
    /// Every kind, for listings and tests.
    pub const ALL: &'static [SamplerKind] = &[SamplerKind::Random];

    /// The name used on the command line and in scene files.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Random => "random",
        }
    }

    /// The kind called `name`, or `None`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|k| k.name() == name)
    }
}

/// A configured sampler: a kind, a seed and what it must know of the film.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampler {
    kind: SamplerKind,
    seed: u64,
    resolution: (u32, u32),
}

/// Which sequence a stream enumerates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Domain {
    Pixel { x: u32, y: u32, index: u32 },
    LightPath { index: u64 },
}

/// The values of one pixel sample or one light path, by dimension.
#[derive(Clone, Copy, Debug)]
pub struct SampleStream {
    sampler: Sampler,
    domain: Domain,
    dimension: u32,
}

impl Sampler {
    /// A sampler of `kind` with `seed`, for a film of `resolution` pixels.
    pub fn new(kind: SamplerKind, seed: u64, resolution: (u32, u32)) -> Self {
        Sampler {
            kind,
            seed,
            resolution,
        }
    }

    /// The kind of point set.
    pub fn kind(&self) -> SamplerKind {
        self.kind
    }

    /// Stream of pixel `(x, y)`'s sample number `index`, at dimension 0.
    pub fn pixel_sample(&self, x: u32, y: u32, index: u32) -> SampleStream {
        SampleStream {
            sampler: *self,
            domain: Domain::Pixel { x, y, index },
            dimension: 0,
        }
    }

    /// Stream of light path number `index` (VPL generation), at dimension 0.
    pub fn light_path(&self, index: u64) -> SampleStream {
        SampleStream {
            sampler: *self,
            domain: Domain::LightPath { index },
            dimension: 0,
        }
    }
}

impl SampleStream {
    /// Move to dimension `dimension`.
    pub fn seek(&mut self, dimension: u32) {
        self.dimension = dimension;
    }

    /// The dimension the next value comes from.
    pub fn dimension(&self) -> u32 {
        self.dimension
    }

    /// Next value in [0, 1).
    pub fn next_1d(&mut self) -> f32 {
        let v = self.value(self.dimension);
        self.dimension += 1;
        v
    }

    /// Next two values, as a point in [0, 1)².
    pub fn next_2d(&mut self) -> Vec2 {
        let x = self.next_1d();
        let y = self.next_1d();
        Vec2::new(x, y)
    }

    fn value(&self, dimension: u32) -> f32 {
        let key = match self.domain {
            Domain::Pixel { x, y, index } => {
                mix64(((x as u64) << 32 | y as u64) ^ mix64(index as u64 ^ 0x9e37_79b9_7f4a_7c15))
            }
            Domain::LightPath { index } => mix64(index ^ 0x5851_f42d_4c95_7f2d) ^ 0xdead_beef,
        };
        let bits = mix64(key ^ mix64(self.sampler.seed ^ mix64(dimension as u64 + 1)));
        u32_to_unit_f32((bits >> 32) as u32)
    }
}

/// Map 32 random bits to [0, 1) without ever returning 1.0: keep the top 24 bits, which f32
/// represents exactly.
pub fn u32_to_unit_f32(v: u32) -> f32 {
    (v >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// SplitMix64 finaliser: a bijective 64-bit mix (Steele, Lea, Flood 2014).
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
