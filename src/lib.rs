//! radiant: instant radiosity as Keller's "15 Years of Instant Radiosity" describes it, ray traced
//! through Debian's Embree, with quasi-Monte Carlo sampling.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod camera;
pub mod converge;
pub mod embree;
pub mod error;
pub mod figures;
pub mod film;
pub mod geometry;
pub mod integrator;
pub mod light;
pub mod limits;
pub mod material;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod simd;
pub mod texture;
pub mod vpl;

pub use error::{Error, Result};
