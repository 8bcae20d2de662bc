//! OpenEXR output (linear float RGB) with the render's provenance in the header, and input of
//! references.
//!
//! Header attributes: `software` (radiant and its version), `comments` (one line describing the
//! render), and `radiant.*` attributes — integrator, sampler, passes, samples (per pixel: passes ×
//! camera samples per pass), seconds, seed, scene — plus
//! pbrt's `renderTimeSeconds` / `samplesPerPixel` so other tools read them too. Every file is
//! written to a temporary name in the target folder and renamed into place, so an interrupted run
//! never leaves a truncated image behind.

use super::Image;
use crate::error::{Error, Result};
use ::exr::meta::attribute::AttributeValue;
use ::exr::prelude::*;
use glam::Vec3;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// What is recorded in an output image's header.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImageMetadata {
    /// Integrator name (`path`, `ir`, …).
    pub integrator: String,
    /// Sampler name.
    pub sampler: String,
    /// Camera samples per pixel accumulated: passes × samples per pass.
    pub samples: u64,
    /// Passes accumulated (for the path tracer equal to `samples`).
    pub passes: u64,
    /// Wall-clock seconds of rendering, scene loading excluded.
    pub seconds: f64,
    /// The render's seed.
    pub seed: u64,
    /// Scene name or path.
    pub scene: String,
    /// Further `key = value` attributes (stored as text under `radiant.<key>`).
    pub extra: Vec<(String, String)>,
}

/// Writes `path` through a temporary file in the same folder, renamed into place on success.
pub(crate) fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::result::Result<(), String>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(Error::io(
            path,
            "cannot write",
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("folder {} does not exist", dir.display()),
            ),
        ));
    }
    if path.is_dir() {
        return Err(Error::io(
            path,
            "cannot write",
            std::io::Error::new(std::io::ErrorKind::Other, "it is a directory"),
        ));
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let file = File::create(&tmp).map_err(|e| Error::io(path, "cannot create", e))?;
        let mut out = BufWriter::new(file);
        write(&mut out).map_err(|message| Error::Image {
            path: path.to_path_buf(),
            message,
        })?;
        let file = out
            .into_inner()
            .map_err(|e| Error::io(path, "cannot write", e.into_error()))?;
        file.sync_all()
            .map_err(|e| Error::io(path, "cannot write", e))?;
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, "cannot rename into place", e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `image` as a linear float RGB OpenEXR at `path`, with `meta` in the header.
///
/// # Errors
/// The folder does not exist or is not writable, or encoding fails.
pub fn write_exr(path: &Path, image: &Image, meta: &ImageMetadata) -> Result<()> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let pixels = image.pixels();
    let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let p = pixels[pos.y() * w + pos.x()];
        (p.x, p.y, p.z)
    });
    let mut attributes = LayerAttributes::named("");
    attributes.software_name = Some(Text::from(concat!("radiant ", env!("CARGO_PKG_VERSION"))));
    attributes.comments = Some(Text::from(
        format!(
            "{} render of {}: {} passes, {} samples per pixel, {:.3} s, sampler {}, seed {}",
            meta.integrator,
            meta.scene,
            meta.passes,
            meta.samples,
            meta.seconds,
            meta.sampler,
            meta.seed
        )
        .as_str(),
    ));
    let text = |s: &str| AttributeValue::Text(Text::from(s));
    let mut put = |k: &str, v: AttributeValue| {
        attributes.other.insert(Text::from(k), v);
    };
    put("radiant.integrator", text(&meta.integrator));
    put("radiant.sampler", text(&meta.sampler));
    put("radiant.samples", text(&meta.samples.to_string()));
    put("radiant.passes", text(&meta.passes.to_string()));
    put("radiant.seconds", AttributeValue::F64(meta.seconds));
    put("radiant.seed", text(&meta.seed.to_string()));
    put("radiant.scene", text(&meta.scene));
    put("radiant.version", text(env!("CARGO_PKG_VERSION")));
    put(
        "renderTimeSeconds",
        AttributeValue::F32(meta.seconds as f32),
    );
    put(
        "samplesPerPixel",
        AttributeValue::I32(meta.samples.min(i32::MAX as u64) as i32),
    );
    for (k, v) in &meta.extra {
        put(&format!("radiant.{k}"), text(v));
    }
    let layer = Layer::new((w, h), attributes, Encoding::FAST_LOSSLESS, channels);
    let exr_image = ::exr::image::Image::from_layer(layer);
    write_atomically(path, |out| {
        // exr needs Seek; write into memory, then stream the bytes out.
        let mut bytes = std::io::Cursor::new(Vec::new());
        exr_image
            .write()
            .non_parallel()
            .to_buffered(&mut bytes)
            .map_err(|e| e.to_string())?;
        out.write_all(bytes.get_ref()).map_err(|e| e.to_string())
    })
}

/// Reads the first RGB(A) layer of an OpenEXR file as linear RGB.
///
/// # Errors
/// The file is missing, unreadable, not an EXR, or has no R, G, B channels.
pub fn read_exr(path: &Path) -> Result<Image> {
    let image = read_first_rgba_layer_from_file(
        path,
        |resolution, _| {
            Image::from_fn(
                resolution.width() as u32,
                resolution.height() as u32,
                |_| Vec3::ZERO,
            )
        },
        |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            let w = img.width() as usize;
            img.set(pos.y() * w + pos.x(), Vec3::new(r, g, b));
        },
    )
    .map_err(|e| match e {
        ::exr::error::Error::Io(io) => Error::io(path, "cannot read", io),
        other => Error::Image {
            path: path.to_path_buf(),
            message: format!("not a readable RGB OpenEXR: {other}"),
        },
    })?;
    Ok(image.layer_data.channel_data.pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trips_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("radiant-exr-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.exr");
        let img = Image::from_fn(5, 3, |i| Vec3::new(i as f32, 0.5, 1e-3 * i as f32));
        let meta = ImageMetadata {
            integrator: "path".into(),
            samples: 4,
            passes: 4,
            ..Default::default()
        };
        write_exr(&path, &img, &meta).unwrap();
        let back = read_exr(&path).unwrap();
        assert_eq!(back, img);
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .collect();
        assert_eq!(leftovers.len(), 1, "only the image itself remains");
        let missing = dir.join("no/such/folder/b.exr");
        let err = write_exr(&missing, &img, &meta).unwrap_err().to_string();
        assert!(err.contains("does not exist"), "{err}");
        let err = read_exr(&dir.join("nothing.exr")).unwrap_err().to_string();
        assert!(
            err.contains("nothing.exr") && err.contains("cannot read"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
