//! Rays, orthonormal frames and the offsets that keep secondary rays off their own surface.

mod frame;
mod ray;

pub use frame::Frame;
pub use ray::{offset_ray_origin, offset_ray_origin_by_axis, Ray};
