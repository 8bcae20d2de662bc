//! Image textures: decoded texels, bilinear lookup with wrapping or clamped coordinates.
//!
//! Files are decoded by the `image` crate (PNG, JPEG, TGA, BMP; OpenEXR through the `exr` crate).
//! Conventions, and why:
//! - **Colour spaces.** Integer texels (8 and 16 bit) of *colour* maps (`map_Kd`, `map_Ks`, glTF
//!   base colour) are sRGB-encoded, as every paint program and exporter writes them, and are
//!   decoded to linear values; *data* maps (`map_Ns`, `map_d`, bump, alpha) are read linearly
//!   (value / max). Float texels (EXR) are linear. Alpha is always linear.
//! - **Coordinates.** `(u, v)` with v pointing up the image (OBJ's convention; the glTF loader
//!   flips its top-down v once, when it reads the mesh): texel row 0 is the top of the image, at
//!   v = 1. A texel's centre is at ((i + ½)/w, 1 − (j + ½)/h).
//! - **Lookup.** Bilinear between the four nearest texel centres; coordinates wrap (repeat) unless
//!   a map asks for clamping (`-clamp on`, glTF's CLAMP_TO_EDGE). Non-finite coordinates read
//!   the texel at (0, 0) rather than producing NaN.
//! - **Storage.** 8-bit texels are kept as 8-bit (4 bytes a texel) and decoded through a
//!   256-entry table at lookup, so a 4096² texture costs 64 MiB, not 256; wider integer and float
//!   texels are kept as linear f32 (16 bytes a texel). [`Texture::bytes`] says what a texture
//!   holds, for the memory estimate ([`crate::limits`]).

use glam::{Vec2, Vec3, Vec4};
use std::sync::OnceLock;

/// How integer texels of a texture are to be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// A colour map: integer texels are sRGB-encoded.
    Colour,
    /// A data map (exponents, opacity, heights): integer texels are linear.
    Data,
}

/// Which value a scalar map (map_Ns, map_d, bump) reads from a texel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Red.
    R,
    /// Green.
    G,
    /// Blue.
    B,
    /// Alpha (MTL's `-imfchan m`, "matte").
    Alpha,
    /// Rec. 709 luminance of the colour (MTL's `-imfchan l`).
    Luminance,
    /// Alpha when the image has an alpha channel, else luminance: what cut-out maps mean in
    /// practice (a PNG with alpha, or a grey mask).
    AlphaOrLuminance,
}

#[derive(Clone, Debug, PartialEq)]
enum Texels {
    /// RGBA, 8 bits; colour channels sRGB-encoded when `srgb`.
    Rgba8 { texels: Vec<[u8; 4]>, srgb: bool },
    /// Linear RGBA floats.
    RgbaF32(Vec<[f32; 4]>),
}

/// A decoded image.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// The file it came from, for messages.
    pub name: String,
    width: u32,
    height: u32,
    has_alpha: bool,
    texels: Texels,
}

/// Where and how a material reads a texture: `uv' = uv ⊙ scale + offset`, then a lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureMap {
    /// Index into the scene's textures.
    pub texture: u32,
    /// MTL `-s`: scale of the texture coordinates.
    pub scale: Vec2,
    /// MTL `-o`: offset of the texture coordinates.
    pub offset: Vec2,
    /// MTL `-clamp on` / glTF CLAMP_TO_EDGE: coordinates clamped to [0, 1] instead of wrapped.
    pub clamp: bool,
    /// The channel a scalar map reads.
    pub channel: Channel,
    /// MTL `-bm`: bump multiplier (1 for other maps).
    pub multiplier: f32,
}

impl TextureMap {
    /// A map of texture `texture` with the identity transform, wrapping, reading `channel`.
    pub fn new(texture: u32, channel: Channel) -> Self {
        TextureMap {
            texture,
            scale: Vec2::ONE,
            offset: Vec2::ZERO,
            clamp: false,
            channel,
            multiplier: 1.0,
        }
    }

    /// The texel value at `uv` (RGBA, linear).
    pub fn rgba(&self, textures: &[Texture], uv: Vec2) -> Vec4 {
        match textures.get(self.texture as usize) {
            Some(t) => t.bilinear(uv * self.scale + self.offset, self.clamp),
            None => Vec4::ONE,
        }
    }

    /// The colour at `uv`, each channel clamped to [0, 1] (a reflectance factor).
    pub fn colour(&self, textures: &[Texture], uv: Vec2) -> Vec3 {
        self.rgba(textures, uv)
            .truncate()
            .clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// The scalar this map reads at `uv` ([`TextureMap::channel`]).
    pub fn scalar(&self, textures: &[Texture], uv: Vec2) -> f32 {
        let c = self.rgba(textures, uv);
        let has_alpha = textures
            .get(self.texture as usize)
            .is_some_and(|t| t.has_alpha);
        match self.channel {
            Channel::R => c.x,
            Channel::G => c.y,
            Channel::B => c.z,
            Channel::Alpha => c.w,
            Channel::Luminance => luminance(c),
            Channel::AlphaOrLuminance if has_alpha => c.w,
            Channel::AlphaOrLuminance => luminance(c),
        }
    }
}

fn luminance(c: Vec4) -> f32 {
    crate::material::luminance(c.truncate())
}

/// sRGB transfer function, decoded: the IEC 61966-2-1 piecewise curve.
pub fn srgb_to_linear(x: f32) -> f32 {
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

fn srgb_table() -> &'static [f32; 256] {
    static TABLE: OnceLock<[f32; 256]> = OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| srgb_to_linear(i as f32 / 255.0)))
}

/// Width and height of an encoded image, read from its header only (nothing is decoded), so
/// the memory a texture will take can be checked before it is allocated. `hint` is the file
/// name, whose extension names the format when the content does not (TGA has no signature).
///
/// # Errors
/// The format is unknown or the header is unreadable; the message says which.
pub fn dimensions(bytes: &[u8], hint: &str) -> Result<(u32, u32), String> {
    reader(bytes, hint)?
        .into_dimensions()
        .map_err(|e| format!("cannot read the image header: {e}"))
}

fn reader<'a>(
    bytes: &'a [u8],
    hint: &str,
) -> Result<image::ImageReader<std::io::Cursor<&'a [u8]>>, String> {
    let mut r = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot read the image: {e}"))?;
    if r.format().is_none() {
        match image::ImageFormat::from_path(hint) {
            Ok(f) => r.set_format(f),
            Err(_) => {
                return Err(
                    "unknown image format; expected PNG, JPEG, TGA, BMP or OpenEXR".to_string(),
                )
            }
        }
    }
    Ok(r)
}

/// Bytes a decoded texture of `width` × `height` texels takes at most (f32 RGBA; 8-bit images
/// take a quarter of it).
pub fn decoded_bytes_at_most(width: u32, height: u32) -> u64 {
    u64::from(width) * u64::from(height) * 16
}

impl Texture {
    /// Decodes an encoded image (`name` is its file name, for the format and for messages).
    ///
    /// # Errors
    /// Unknown format, corrupt data, or an empty image; the message says what.
    pub fn decode(bytes: &[u8], name: &str, encoding: Encoding) -> Result<Texture, String> {
        let image = reader(bytes, name)?
            .decode()
            .map_err(|e| format!("cannot decode the image: {e}"))?;
        Ok(Texture::from_image(image, name, encoding))
    }

    /// A texture from an image the `image` crate decoded.
    pub fn from_image(image: image::DynamicImage, name: &str, encoding: Encoding) -> Texture {
        use image::DynamicImage as D;
        let (width, height) = (image.width(), image.height());
        let has_alpha = image.color().has_alpha();
        let srgb = encoding == Encoding::Colour;
        let texels = match image {
            D::ImageLuma8(_) | D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => {
                Texels::Rgba8 {
                    texels: image.into_rgba8().pixels().map(|p| p.0).collect(),
                    srgb,
                }
            }
            D::ImageRgb32F(_) | D::ImageRgba32F(_) => {
                Texels::RgbaF32(image.into_rgba32f().pixels().map(|p| p.0).collect())
            }
            // 16-bit integers: decoded from sRGB like 8-bit ones, kept as floats.
            other => {
                let decode = |x: u16| {
                    let v = f32::from(x) / 65535.0;
                    if srgb {
                        srgb_to_linear(v)
                    } else {
                        v
                    }
                };
                Texels::RgbaF32(
                    other
                        .into_rgba16()
                        .pixels()
                        .map(|p| {
                            let [r, g, b, a] = p.0;
                            [decode(r), decode(g), decode(b), f32::from(a) / 65535.0]
                        })
                        .collect(),
                )
            }
        };
        Texture {
            name: name.to_string(),
            width,
            height,
            has_alpha,
            texels,
        }
    }

    /// A texture from 8-bit RGBA texels, row 0 at the top (`srgb`: colour channels sRGB-encoded).
    /// `None` when the sizes disagree or are zero.
    pub fn from_rgba8(
        name: &str,
        width: u32,
        height: u32,
        texels: Vec<[u8; 4]>,
        srgb: bool,
    ) -> Option<Texture> {
        (width > 0 && height > 0 && texels.len() as u64 == u64::from(width) * u64::from(height))
            .then(|| Texture {
                name: name.to_string(),
                width,
                height,
                has_alpha: texels.iter().any(|t| t[3] != 255),
                texels: Texels::Rgba8 { texels, srgb },
            })
    }

    /// Width and height in texels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// True when the image had an alpha channel.
    pub fn has_alpha(&self) -> bool {
        self.has_alpha
    }

    /// Everything that decides the texture's values, in byte chunks for a fingerprint (a resumed
    /// render must refuse a texture that changed): size, encoding, then the texels in order.
    pub fn for_each_content_chunk(&self, mut f: impl FnMut(&[u8])) {
        f(&self.width.to_le_bytes());
        f(&self.height.to_le_bytes());
        f(&[self.has_alpha as u8]);
        match &self.texels {
            Texels::Rgba8 { texels, srgb } => {
                f(&[0, *srgb as u8]);
                f(texels.as_flattened());
            }
            Texels::RgbaF32(t) => {
                f(&[1]);
                for chunk in t.chunks(256) {
                    let bytes: Vec<u8> = chunk
                        .as_flattened()
                        .iter()
                        .flat_map(|c| c.to_bits().to_le_bytes())
                        .collect();
                    f(&bytes);
                }
            }
        }
    }

    /// Bytes the texels take.
    pub fn bytes(&self) -> u64 {
        match &self.texels {
            Texels::Rgba8 { texels, .. } => texels.len() as u64 * 4,
            Texels::RgbaF32(t) => t.len() as u64 * 16,
        }
    }

    /// Texel (i, j), j = 0 the top row, as linear RGBA.
    fn texel(&self, i: u32, j: u32) -> Vec4 {
        let k = j as usize * self.width as usize + i as usize;
        match &self.texels {
            Texels::Rgba8 { texels, srgb } => {
                let [r, g, b, a] = texels[k];
                let alpha = f32::from(a) / 255.0;
                if *srgb {
                    let t = srgb_table();
                    Vec4::new(t[r as usize], t[g as usize], t[b as usize], alpha)
                } else {
                    Vec4::new(f32::from(r), f32::from(g), f32::from(b), 0.0) / 255.0
                        + Vec4::new(0.0, 0.0, 0.0, alpha)
                }
            }
            Texels::RgbaF32(t) => Vec4::from_array(t[k]),
        }
    }

    /// Bilinear lookup at `uv` (v up), wrapping unless `clamp`.
    pub fn bilinear(&self, uv: Vec2, clamp: bool) -> Vec4 {
        let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
        let (w, h) = (self.width as f32, self.height as f32);
        // Continuous texel coordinates, texel centres at integers.
        let x = uv.x * w - 0.5;
        let y = (1.0 - uv.y) * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let index = |c: f32, n: u32| -> u32 {
            let n = i64::from(n);
            let c = c as i64; // saturating for huge values
            let i = if clamp {
                c.clamp(0, n - 1)
            } else {
                c.rem_euclid(n)
            };
            i as u32
        };
        let (i0, i1) = (index(x0, self.width), index(x0 + 1.0, self.width));
        let (j0, j1) = (index(y0, self.height), index(y0 + 1.0, self.height));
        let top = self.texel(i0, j0) * (1.0 - fx) + self.texel(i1, j0) * fx;
        let bottom = self.texel(i0, j1) * (1.0 - fx) + self.texel(i1, j1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Texture {
        // 2×2: top row red, green; bottom row blue, white (sRGB 255 = linear 1).
        Texture::from_rgba8(
            "checker",
            2,
            2,
            vec![
                [255, 0, 0, 255],
                [0, 255, 0, 255],
                [0, 0, 255, 255],
                [255, 255, 255, 0],
            ],
            true,
        )
        .unwrap()
    }

    #[test]
    fn texel_centres_read_their_texel_and_v_points_up() {
        let t = checker();
        assert_eq!(
            t.bilinear(Vec2::new(0.25, 0.75), false),
            Vec4::new(1.0, 0.0, 0.0, 1.0)
        );
        assert_eq!(
            t.bilinear(Vec2::new(0.75, 0.75), false),
            Vec4::new(0.0, 1.0, 0.0, 1.0)
        );
        assert_eq!(
            t.bilinear(Vec2::new(0.25, 0.25), false),
            Vec4::new(0.0, 0.0, 1.0, 1.0)
        );
        assert_eq!(
            t.bilinear(Vec2::new(0.75, 0.25), false),
            Vec4::new(1.0, 1.0, 1.0, 0.0)
        );
        assert!(t.has_alpha());
    }

    #[test]
    fn lookups_wrap_or_clamp_and_interpolate() {
        let t = checker();
        // Wrapping: u + 1 and v − 3 read the same texel.
        assert_eq!(
            t.bilinear(Vec2::new(1.25, -2.25), false),
            t.bilinear(Vec2::new(0.25, 0.75), false)
        );
        // Half-way between red and green centres, in the top row.
        let mid = t.bilinear(Vec2::new(0.5, 0.75), false);
        assert!((mid - Vec4::new(0.5, 0.5, 0.0, 1.0)).abs().max_element() < 1e-6);
        // At u = 0 wrapping mixes the left and right columns; clamping keeps the left one.
        assert_eq!(
            t.bilinear(Vec2::new(0.0, 0.75), true),
            Vec4::new(1.0, 0.0, 0.0, 1.0)
        );
        let wrapped = t.bilinear(Vec2::new(0.0, 0.75), false);
        assert!(
            (wrapped - Vec4::new(0.5, 0.5, 0.0, 1.0))
                .abs()
                .max_element()
                < 1e-6
        );
        // No NaN out of a NaN coordinate.
        assert!(t.bilinear(Vec2::NAN, false).is_finite());
    }

    #[test]
    fn eight_bit_colour_is_decoded_from_srgb_and_data_is_not() {
        let grey = |srgb| Texture::from_rgba8("g", 1, 1, vec![[128, 128, 128, 128]], srgb).unwrap();
        let c = grey(true).bilinear(Vec2::splat(0.5), false);
        assert!((c.x - 0.2158605).abs() < 1e-6, "{c}");
        assert!(
            (c.w - 128.0 / 255.0).abs() < 1e-6,
            "alpha stays linear: {c}"
        );
        let d = grey(false).bilinear(Vec2::splat(0.5), false);
        assert!((d.x - 128.0 / 255.0).abs() < 1e-6, "{d}");
        assert_eq!(grey(true).bytes(), 4);
    }

    #[test]
    fn png_files_decode_through_the_image_crate() {
        let mut png = Vec::new();
        let pixels: Vec<u8> = [[255u8, 0, 0], [0, 0, 255]].concat();
        image::ImageEncoder::write_image(
            image::codecs::png::PngEncoder::new(&mut png),
            &pixels,
            2,
            1,
            image::ExtendedColorType::Rgb8,
        )
        .unwrap();
        assert_eq!(dimensions(&png, "t.png").unwrap(), (2, 1));
        let t = Texture::decode(&png, "t.png", Encoding::Colour).unwrap();
        assert_eq!(t.size(), (2, 1));
        assert!(!t.has_alpha());
        assert_eq!(
            t.bilinear(Vec2::new(0.75, 0.5), true),
            Vec4::new(0.0, 0.0, 1.0, 1.0)
        );
        let e = Texture::decode(b"not an image", "t.xyz", Encoding::Colour).unwrap_err();
        assert!(e.contains("unknown image format"), "{e}");
    }
}
