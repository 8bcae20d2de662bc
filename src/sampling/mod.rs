//! The sampling layer: every random decision of every integrator is drawn here.
//!
//! Contract: a [`SampleStream`] is opened for one (pixel, sample index) or one light path index; it
//! yields values in [0, 1) (never 1.0) by dimension, and [`SampleStream::seek`] moves to a dimension
//! named in [`dimensions`]. A value depends only on (pixel or path index, sample index, dimension,
//! seed, sampler kind, film resolution, samples per pixel for `jittered`): never on thread
//! scheduling, so renders are bitwise reproducible for any thread count. A stream is a small
//! `Copy` value (≤ 48 bytes); no generator allocates or keeps tables per sampler.
//!
//! | kind       | pixel sample (x, y, s)                              | light path p (VPL set k: p ∈ [kN, (k+1)N)) |
//! |------------|-----------------------------------------------------|-------------------------------------|
//! | `random`   | PCG32 stream keyed by (seed, x, y, s); dim d = output d | PCG32 stream keyed by (seed′, p)   |
//! | `jittered` | n strata per 2-D pair / 1-D decision, shuffled per pair and pixel, for dims < `bounce(4)`; hashed random above | as `random` |
//! | `halton`   | global scrambled Halton, index `s·2^j3^k + i_p` (pixel's own residue class) | global scrambled Halton, index p |
//! | `sobol`    | Owen-scrambled Sobol' (Burley), index s, scramble seed per pixel | one Owen-scrambled Sobol' sequence, index p |
//! | `lattice`  | Korobov lattice sequence `{Φ_2(s)·g}`, Cranley–Patterson shift per pixel | the same sequence, index p, one shift |
//!
//! seed′ = a hash of (seed, "light"): camera and light paths are scrambled independently, so the
//! k-th sample of a pixel can be paired with VPL set k without the two being correlated.
//!
//! Per-pixel enumeration, the decision:
//! - `sobol` gives each pixel the whole Sobol' sequence under its own Owen scramble (seed hashed
//!   from the pixel), not a subsequence of one film-wide sequence enumerated in elementary
//!   intervals (Grünschloß et al. 2012, pbrt-v4 `SobolSampler`). With 32-bit indices the
//!   film-wide enumeration leaves `2^32 / 4^m` samples per pixel at a resolution of 2^m (only 2^12
//!   for 1024 × 1024), while the per-pixel scramble gives every pixel 2^32 samples whose first 2^m
//!   form a (0, m, 2)-net inside the pixel. Neighbouring pixels are decorrelated by the scramble,
//!   which is also what Burley (2020) and pbrt-v4's `PaddedSobolSampler` do. The pixel's k-th
//!   sample is simply index k.
//! - `halton` does enumerate one global sequence per pixel (pbrt-v4 `HaltonSampler`): the Halton
//!   radical inverses invert cheaply digit by digit, and indices stay below 2^64 for 2^32 samples
//!   per pixel. See [`halton`] for where it differs from pbrt-v4.
//! - `lattice` shifts one lattice sequence per pixel: a shifted lattice stays a lattice.
//!
//! Where this differs from pbrt-v4 overall: pbrt-v4's default is `zsobol` (Morton-ordered
//! global Sobol', Ahmed & Wonka 2020), which spreads a pixel's samples blue-noise-like across
//! neighbours; radiant keeps each pixel's k-th sample at index k so it can be tied to VPL set k
//! (interleaved sampling across passes). Values are 24-bit (`(v >> 8)·2^-24`), so 1.0 never occurs.
//!
//! Left out deliberately: the exact full-float mapping of Keller–Wächter–Binder §2.1 (costly,
//! not needed at 24 bits); Sobol' dimensions beyond [`sobol::SOBOL_DIMENSIONS`] (padding instead).

pub mod dimensions;
pub mod discrepancy;
mod distribution;
pub mod halton;
mod hash;
pub mod jittered;
pub mod lattice;
pub mod random;
pub mod sobol;
pub mod warp;

pub use distribution::Distribution1D;

use glam::Vec2;
use hash::hash_combine;

/// The largest f32 below 1, `1 − 2^-24`.
pub const ONE_MINUS_EPSILON: f32 = 1.0 - 1.0 / 16_777_216.0;

/// Which point set feeds the integrators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum SamplerKind {
    /// Independent pseudo-random numbers (PCG32).
    Random,
    /// Jittered strata in the first dimensions, pseudo-random above.
    Jittered,
    /// Scrambled Halton sequence, enumerated per pixel.
    Halton,
    /// Owen-scrambled Sobol' sequence, one scramble per pixel: the default, since it gave instant
    /// radiosity its lowest equal-time error (docs/instant-radiosity/equal-time).
    #[default]
    Sobol,
    /// Korobov rank-1 lattice sequence, shifted per pixel.
    Lattice,
}

impl SamplerKind {
    /// Every kind, for listings and tests.
    pub const ALL: &'static [SamplerKind] = &[
        SamplerKind::Random,
        SamplerKind::Jittered,
        SamplerKind::Halton,
        SamplerKind::Sobol,
        SamplerKind::Lattice,
    ];

    /// The name used on the command line and in scene files.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Random => "random",
            SamplerKind::Jittered => "jittered",
            SamplerKind::Halton => "halton",
            SamplerKind::Sobol => "sobol",
            SamplerKind::Lattice => "lattice",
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
    samples_per_pixel: Option<u32>,
    /// `jittered`: strata per round and grid columns.
    strata: (u32, u32),
    /// `halton`: the film-scaled enumeration.
    halton: halton::PixelLayout,
    /// `hash_combine(seed, CAMERA_PATHS)` and `hash_combine(seed, LIGHT_PATHS)`, hashed once
    /// rather than per stream.
    camera_key: u64,
    light_key: u64,
    /// `hash_combine(seed, CAUSTIC_PATHS)`.
    caustic_key: u64,
    /// `hash_combine(seed, DIRECT_LIGHTS)`.
    direct_key: u64,
}

/// Tags separating the camera and light-path key spaces.
const CAMERA_PATHS: u64 = 0x6361_6d65_7261;
const LIGHT_PATHS: u64 = 0x6c69_6768_7400;
const CAUSTIC_PATHS: u64 = 0x6361_7573_7463;
const DIRECT_LIGHTS: u64 = 0x6469_7265_6374;

/// The per-kind state of one stream.
#[derive(Clone, Copy, Debug)]
enum Generator {
    Random(random::RandomStream),
    Jittered(jittered::JitteredStream),
    Halton(halton::HaltonStream),
    Sobol(sobol::SobolStream),
    Lattice(lattice::LatticeStream),
}

/// The values of one pixel sample or one light path, by dimension.
#[derive(Clone, Copy, Debug)]
pub struct SampleStream {
    generator: Generator,
    dimension: u32,
}

impl Sampler {
    /// A sampler of `kind` with `seed`, for a film of `resolution` pixels. The sample count is
    /// unknown (progressive rendering) until [`Sampler::with_samples_per_pixel`].
    pub fn new(kind: SamplerKind, seed: u64, resolution: (u32, u32)) -> Self {
        Sampler {
            kind,
            seed,
            resolution,
            samples_per_pixel: None,
            strata: jittered::strata_grid(None),
            halton: halton::PixelLayout::new(resolution),
            camera_key: hash_combine(seed, CAMERA_PATHS),
            light_key: hash_combine(seed, LIGHT_PATHS),
            caustic_key: hash_combine(seed, CAUSTIC_PATHS),
            direct_key: hash_combine(seed, DIRECT_LIGHTS),
        }
    }

    /// The same sampler told that each pixel takes `n` samples (0: unknown). Only `jittered`
    /// uses it (n strata per round); the sequences are extensible and ignore it.
    pub fn with_samples_per_pixel(mut self, n: u32) -> Self {
        self.samples_per_pixel = (n > 0).then_some(n);
        self.strata = jittered::strata_grid(self.samples_per_pixel);
        self
    }

    /// The kind of point set.
    pub fn kind(&self) -> SamplerKind {
        self.kind
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The film resolution the sampler enumerates pixels for.
    pub fn resolution(&self) -> (u32, u32) {
        self.resolution
    }

    /// Samples per pixel, if known.
    pub fn samples_per_pixel(&self) -> Option<u32> {
        self.samples_per_pixel
    }

    /// Stream of pixel `(x, y)`'s sample number `index`, at dimension 0.
    // Always inlined: the render loop runs in AVX2 code (`simd`), and out of line this would run
    // its baseline x86-64 build.
    #[inline(always)]
    pub fn pixel_sample(&self, x: u32, y: u32, index: u32) -> SampleStream {
        let camera = self.camera_key;
        let pixel_key = hash_combine(hash_combine(camera, x as u64), y as u64);
        let generator = match self.kind {
            SamplerKind::Random => Generator::Random(random::RandomStream::new(hash_combine(
                pixel_key,
                index as u64,
            ))),
            SamplerKind::Jittered => {
                Generator::Jittered(jittered::JitteredStream::new(pixel_key, index, self.strata))
            }
            SamplerKind::Halton => Generator::Halton(halton::HaltonStream::pixel(
                &self.halton,
                x,
                y,
                index,
                camera,
            )),
            SamplerKind::Sobol => Generator::Sobol(sobol::SobolStream::new(index, pixel_key)),
            SamplerKind::Lattice => {
                Generator::Lattice(lattice::LatticeStream::new(index, pixel_key))
            }
        };
        SampleStream {
            generator,
            dimension: 0,
        }
    }

    /// Stream of light path number `index` (VPL generation), at dimension 0: point `index` of one
    /// global sequence, scrambled independently of the camera paths.
    pub fn light_path(&self, index: u64) -> SampleStream {
        self.global_path(self.light_key, index)
    }

    /// Stream of caustic light path number `index` (light tracing onto the film): a sequence of
    /// its own, scrambled independently of the VPL light paths, so the two budgets are
    /// independent estimates.
    pub fn caustic_path(&self, index: u64) -> SampleStream {
        self.global_path(self.caustic_key, index)
    }

    /// Stream of emitter VPL number `index` (instant radiosity's direct light): a sequence of its
    /// own, scrambled independently of the light paths, so that the number of points on the
    /// lights is chosen apart from the number of paths and each set stays a whole sequence.
    pub fn direct_light(&self, index: u64) -> SampleStream {
        self.global_path(self.direct_key, index)
    }

    /// Point `index` of the global sequence keyed `light` (the seed hashed with its domain).
    fn global_path(&self, light: u64, index: u64) -> SampleStream {
        // 32-bit sequences: each block of 2^32 paths gets its own scramble.
        let block = hash_combine(light, index >> 32);
        let generator = match self.kind {
            SamplerKind::Random | SamplerKind::Jittered => {
                Generator::Random(random::RandomStream::new(hash_combine(light, index)))
            }
            SamplerKind::Halton => Generator::Halton(halton::HaltonStream::global(index, light)),
            SamplerKind::Sobol => Generator::Sobol(sobol::SobolStream::new(index as u32, block)),
            SamplerKind::Lattice => {
                Generator::Lattice(lattice::LatticeStream::new(index as u32, block))
            }
        };
        SampleStream {
            generator,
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
    ///
    /// The default sampler's common case, a true Sobol' dimension, is inlined into the caller
    /// (and so compiled for AVX2/BMI2 inside the integrators' [`crate::simd`] trampolines); the
    /// other generators and the padded dimensions take one call.
    #[inline(always)]
    pub fn next_1d(&mut self) -> f32 {
        let d = self.dimension;
        self.dimension = d.wrapping_add(1);
        if let Generator::Sobol(g) = &self.generator {
            if d < sobol::SOBOL_DIMENSIONS {
                return g.sample_sobol_dimension(d);
            }
        }
        self.sample_other(d)
    }

    /// Value `d` of every generator (the out-of-line part of [`SampleStream::next_1d`]).
    #[inline(never)]
    fn sample_other(&mut self, d: u32) -> f32 {
        match &mut self.generator {
            Generator::Random(g) => g.sample(d),
            Generator::Jittered(g) => g.sample(d),
            Generator::Halton(g) => g.sample(d),
            Generator::Sobol(g) => g.sample(d),
            Generator::Lattice(g) => g.sample(d),
        }
    }

    /// Values of the eight dimensions `first .. first + 8` at once, each bitwise what
    /// [`SampleStream::next_1d`] gives there, where that is cheaper than drawing them one by one:
    /// the `sobol` sampler's true dimensions on a CPU with AVX2 ([`crate::simd`]), in the code the
    /// integrators compile for it. `None` otherwise: draw the values one by one.
    #[inline(always)]
    pub fn block8(&self, first: u32) -> Option<[f32; 8]> {
        #[cfg(target_arch = "x86_64")]
        if let Generator::Sobol(g) = &self.generator {
            if first <= sobol::SOBOL_DIMENSIONS - 8 && crate::simd::avx2_fma() {
                // SAFETY: `avx2_fma` has checked that the CPU has AVX2.
                #[allow(unsafe_code)]
                return Some(unsafe { g.block8(first) });
            }
        }
        None
    }

    /// [`SampleStream::block8`] for a caller compiled for AVX-512 (the path tracer's wavefront):
    /// the seeds' 64-bit multiplies in AVX-512DQ where the CPU has it, inlined there.
    #[inline(always)]
    pub fn block8_wide(&self, first: u32) -> Option<[f32; 8]> {
        #[cfg(target_arch = "x86_64")]
        if let Generator::Sobol(g) = &self.generator {
            if first <= sobol::SOBOL_DIMENSIONS - 8 && crate::simd::avx512() {
                // SAFETY: `avx512` has checked that the CPU has AVX2 and AVX-512F, DQ and VL.
                #[allow(unsafe_code)]
                return Some(unsafe { g.block8_avx512(first) });
            }
        }
        self.block8(first)
    }

    /// Asks the CPU to bring the memory of the first bounce block's values (dimensions
    /// `bounce(0) ..`) into cache now, so that they are there when the path's first vertex
    /// reads them (after the camera ray has been traced): the `sobol` sampler's four byte-table
    /// rows of this sample's shuffled index. A hint only; no value changes.
    #[inline(always)]
    pub fn prefetch_first_bounce(&self) {
        if let Generator::Sobol(g) = &self.generator {
            g.prefetch(dimensions::bounce(0));
        }
    }

    /// Next two values, as a point in [0, 1)².
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        let x = self.next_1d();
        let y = self.next_1d();
        Vec2::new(x, y)
    }
}

/// Map 32 random bits to [0, 1) without ever returning 1.0: keep the top 24 bits, which f32
/// represents exactly: `(v >> 8)·2^-24`.
#[inline]
pub fn u32_to_unit_f32(v: u32) -> f32 {
    (v >> 8) as f32 * (1.0 / 16_777_216.0)
}

#[cfg(test)]
pub(crate) mod testing {
    /// Whether 2^m points (32-bit fixed point) form a (0, m, 2)-net in base 2: exactly one point in
    /// every elementary interval `[a/2^k, (a+1)/2^k) × [b/2^(m−k), (b+1)/2^(m−k))`, k = 0..=m.
    pub(crate) fn is_base2_net(points: &[(u32, u32)], m: u32) -> bool {
        if points.len() != 1 << m {
            return false;
        }
        (0..=m).all(|k| {
            let mut hit = vec![false; 1 << m];
            points.iter().all(|&(x, y)| {
                let cx = if k == 0 { 0 } else { (x >> (32 - k)) as usize };
                let cy = if k == m {
                    0
                } else {
                    (y >> (32 - (m - k))) as usize
                };
                let cell = (cx << (m - k)) | cy;
                !std::mem::replace(&mut hit[cell], true)
            })
        })
    }

    /// A unit value of the 24-bit grid back to 32-bit fixed point (exact).
    pub(crate) fn fixed(v: f32) -> u32 {
        ((v as f64 * 16_777_216.0) as u32) << 8
    }
}

#[cfg(test)]
mod tests;
