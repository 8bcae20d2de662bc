//! The sRGB PNG preview written beside every EXR.
//!
//! Display transform: the linear value is clamped to [0, 1] and encoded with the sRGB transfer
//! function (IEC 61966-2-1), no tone curve: the preview shows what a viewer of the EXR at exposure
//! 0 would see.

use super::Image;
use crate::error::{Error, Result};
use std::path::Path;

/// sRGB opto-electronic transfer function of a linear value in [0, 1].
pub fn srgb_encode(linear: f32) -> f32 {
    let c = if linear.is_finite() {
        linear.clamp(0.0, 1.0)
    } else {
        0.0
    };
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Writes `image` as an 8-bit sRGB PNG at `path` (atomically, like the EXR).
///
/// # Errors
/// The file cannot be created or written.
pub fn write_png_preview(path: &Path, image: &Image) -> Result<()> {
    let mut data = Vec::with_capacity(image.pixels().len() * 3);
    for p in image.pixels() {
        for c in p.to_array() {
            data.push((srgb_encode(c) * 255.0 + 0.5) as u8);
        }
    }
    super::exr::write_atomically(path, |file| {
        let mut encoder = ::png::Encoder::new(file, image.width(), image.height());
        encoder.set_color(::png::ColorType::Rgb);
        encoder.set_depth(::png::BitDepth::Eight);
        encoder.set_source_srgb(::png::SrgbRenderingIntent::Perceptual);
        let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(&data).map_err(|e| e.to_string())?;
        writer.finish().map_err(|e| e.to_string())
    })
    .map_err(|e| match e {
        Error::Image { message, .. } => Error::Image {
            path: path.to_path_buf(),
            message,
        },
        other => other,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_curve_endpoints_and_knee() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_encode(0.18) - 0.4613).abs() < 1e-3);
        assert_eq!(srgb_encode(f32::NAN), 0.0);
        assert_eq!(srgb_encode(7.0), srgb_encode(1.0));
    }
}
