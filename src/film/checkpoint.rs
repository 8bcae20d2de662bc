//! Checkpoints: the accumulation state of a render on disk, bit-exact, so that a killed render
//! resumes and ends with the image an uninterrupted run gives.
//!
//! A film is a sum over passes and a pass is defined by its index alone, so the state of a render
//! after `K` passes is the film (width, height, `K`, per-pixel Σ I_k and Σ I_k² in f64) plus what
//! identifies the render (scene, integrator, sampler, seed, …). Resuming adds passes `K, K+1, …`
//! to the stored sums in the same order an uninterrupted run would, so the result is bitwise equal.
//!
//! # Format (version 1, little-endian)
//! ```text
//! magic    8 bytes  "RDNTCKPT"
//! version  u32      1
//! count    u32      number of settings pairs
//! count ×  (u32 length, UTF-8 key) (u32 length, UTF-8 value)
//! width    u32
//! height   u32
//! passes   u64
//! sum      width·height × 3 f64 (r, g, b per pixel, row-major)
//! sum_sq   width·height × 3 f64
//! check    u64      FNV-1a 64 of every byte before it
//! ```
//! Decisions: a hand-written binary format rather than serde (no new crate, and f64 bit patterns
//! are stored as they are — a text format would need care to round-trip them). The settings are
//! free-form `key = value` text pairs, compared as text: the film layer need not know what
//! identifies a render, and new keys need no format change. The trailing checksum turns a
//! truncated or damaged file into a clear error rather than a wrong image. Files are written
//! through a temporary name, fsynced and renamed into place ([`super::exr`]'s `write_atomically`),
//! so a kill at any moment leaves either the previous checkpoint or the new one.
//!
//! Left out: compression (a checkpoint is 48 bytes per pixel, written every minute or so; a 1080p
//! film is 100 MB, which a disk writes in well under a second).

use super::exr::write_atomically;
use super::Film;
use crate::error::{Error, Result};
use glam::DVec3;
use std::io::Write;
use std::path::Path;

/// File magic.
pub const CHECKPOINT_MAGIC: [u8; 8] = *b"RDNTCKPT";
/// Format version written by this build; other versions are refused.
pub const CHECKPOINT_VERSION: u32 = 2;

/// A film together with the settings that produced it.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// What identifies the render, as `(key, value)` text; a resume must match every pair.
    pub settings: Vec<(String, String)>,
    /// The accumulation state.
    pub film: Film,
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a 64 continued over `bytes`: h ← (h ⊕ byte) · 1099511628211.
fn fnv1a64_from(hash: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(hash, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// FNV-1a 64 of `bytes`: a stable fingerprint (the same on every platform and Rust release,
/// unlike `std`'s hasher), used for the checksum and to identify a scene's geometry.
pub fn fingerprint(bytes: &[u8]) -> u64 {
    fnv1a64(bytes)
}

/// FNV-1a 64 from the standard offset basis 14695981039346656037.
fn fnv1a64(bytes: &[u8]) -> u64 {
    fnv1a64_from(FNV_OFFSET, bytes)
}

/// Reads little-endian fields from a byte slice, failing with the file's name.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return Err(bad(
                self.path,
                format!("truncated: the file ends inside the {what}"),
            ));
        };
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self, what: &str) -> Result<u32> {
        let mut b = [0u8; 4];
        b.copy_from_slice(self.take(4, what)?);
        Ok(u32::from_le_bytes(b))
    }
    fn u64(&mut self, what: &str) -> Result<u64> {
        let mut b = [0u8; 8];
        b.copy_from_slice(self.take(8, what)?);
        Ok(u64::from_le_bytes(b))
    }
    fn text(&mut self, what: &str) -> Result<String> {
        let n = self.u32(what)? as usize;
        let bytes = self.take(n, what)?;
        String::from_utf8(bytes.to_vec())
            .map_err(|_| bad(self.path, format!("the {what} is not UTF-8")))
    }
    fn dvec3s(&mut self, n: usize, what: &str) -> Result<Vec<DVec3>> {
        let bytes = self.take(n.saturating_mul(24), what)?;
        Ok(bytes
            .chunks_exact(24)
            .map(|c| {
                let f = |i: usize| {
                    let mut b = [0u8; 8];
                    b.copy_from_slice(&c[8 * i..8 * i + 8]);
                    f64::from_le_bytes(b)
                };
                DVec3::new(f(0), f(1), f(2))
            })
            .collect())
    }
}

/// Streams a checkpoint's bytes into `out`, computing the checksum on the way (no second copy of
/// the film in memory).
fn write_parts(
    out: &mut impl Write,
    settings: &[(String, String)],
    f: &Film,
) -> std::io::Result<()> {
    struct Hashing<'a, W: Write> {
        out: &'a mut W,
        hash: u64,
    }
    impl<W: Write> Hashing<'_, W> {
        fn put(&mut self, bytes: &[u8]) -> std::io::Result<()> {
            self.hash = fnv1a64_from(self.hash, bytes);
            self.out.write_all(bytes)
        }
    }
    let mut h = Hashing {
        out,
        hash: FNV_OFFSET,
    };
    h.put(&CHECKPOINT_MAGIC)?;
    h.put(&CHECKPOINT_VERSION.to_le_bytes())?;
    h.put(&(settings.len() as u32).to_le_bytes())?;
    for (k, v) in settings {
        for s in [k, v] {
            h.put(&(s.len() as u32).to_le_bytes())?;
            h.put(s.as_bytes())?;
        }
    }
    h.put(&f.width.to_le_bytes())?;
    h.put(&f.height.to_le_bytes())?;
    h.put(&f.passes.to_le_bytes())?;
    let means = [f.image_mean_sum, f.image_mean_sum_sq];
    for v in means.iter().chain(&f.sum).chain(&f.sum_sq) {
        let [r, g, b] = v.to_array().map(f64::to_le_bytes);
        let mut px = [0u8; 24];
        px[..8].copy_from_slice(&r);
        px[8..16].copy_from_slice(&g);
        px[16..].copy_from_slice(&b);
        h.put(&px)?;
    }
    let check = h.hash;
    h.out.write_all(&check.to_le_bytes())
}

fn bad(path: &Path, message: String) -> Error {
    Error::Parse {
        location: crate::error::Location::new(path, None),
        message: format!("not a usable radiant checkpoint: {message}"),
    }
}

impl Checkpoint {
    /// The file's bytes (see the module doc for the layout).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(64 + self.film.sum.len() * 48);
        // Writing into a Vec cannot fail.
        let _ = write_parts(&mut out, &self.settings, &self.film);
        out
    }

    /// Writes `film` with `settings` to `path` atomically (temporary file, fsync, rename),
    /// without copying the film.
    ///
    /// # Errors
    /// The folder is missing or not writable.
    pub fn save(path: &Path, settings: &[(String, String)], film: &Film) -> Result<()> {
        write_atomically(path, |out| {
            write_parts(out, settings, film).map_err(|e| e.to_string())
        })
    }

    /// Parses a checkpoint; `path` names it in messages.
    ///
    /// # Errors
    /// Not a checkpoint (magic), another format version, truncated, damaged (checksum), or sizes
    /// that do not fit together.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Checkpoint> {
        if bytes.len() < 8 || bytes[..8] != CHECKPOINT_MAGIC {
            return Err(bad(path, "it does not start with \"RDNTCKPT\"".into()));
        }
        let mut r = Reader { bytes, at: 8, path };
        let version = r.u32("version")?;
        if version != CHECKPOINT_VERSION {
            return Err(bad(
                path,
                format!(
                    "format version {version}; this radiant reads version {CHECKPOINT_VERSION}"
                ),
            ));
        }
        if bytes.len() < 8 + 4 + 8 {
            return Err(bad(path, "truncated".into()));
        }
        let (body, check) = bytes.split_at(bytes.len() - 8);
        let mut c = [0u8; 8];
        c.copy_from_slice(check);
        if fnv1a64(body) != u64::from_le_bytes(c) {
            return Err(bad(
                path,
                "checksum mismatch (truncated or damaged file)".into(),
            ));
        }
        let mut r = Reader {
            bytes: body,
            at: r.at,
            path,
        };
        let count = r.u32("settings count")?;
        let mut settings = Vec::new();
        for _ in 0..count {
            let k = r.text("settings key")?;
            let v = r.text("settings value")?;
            settings.push((k, v));
        }
        let width = r.u32("width")?;
        let height = r.u32("height")?;
        let passes = r.u64("pass count")?;
        let means = r.dvec3s(2, "sums of the pass means")?;
        let n = width as usize * height as usize;
        if (body.len() - r.at) as u128 != n as u128 * 48 {
            return Err(bad(
                path,
                format!(
                    "{} bytes of pixel data for a {width}x{height} film, expected {}",
                    body.len() - r.at,
                    n as u128 * 48
                ),
            ));
        }
        let sum = r.dvec3s(n, "sums")?;
        let sum_sq = r.dvec3s(n, "sums of squares")?;
        Ok(Checkpoint {
            settings,
            film: Film {
                width,
                height,
                sum,
                sum_sq,
                passes,
                image_mean_sum: means[0],
                image_mean_sum_sq: means[1],
            },
        })
    }

    /// Writes the checkpoint atomically (temporary file, fsync, rename).
    ///
    /// # Errors
    /// The folder is missing or not writable.
    pub fn write(&self, path: &Path) -> Result<()> {
        Checkpoint::save(path, &self.settings, &self.film)
    }

    /// Reads a checkpoint file.
    ///
    /// # Errors
    /// As [`Checkpoint::from_bytes`], or the file cannot be read.
    pub fn read(path: &Path) -> Result<Checkpoint> {
        if path.is_dir() {
            return Err(Error::io(
                path,
                "cannot read checkpoint",
                std::io::Error::other("is a directory, expected a checkpoint file"),
            ));
        }
        let bytes =
            std::fs::read(path).map_err(|e| Error::io(path, "cannot read checkpoint", e))?;
        Checkpoint::from_bytes(&bytes, path)
    }

    /// Checks that this checkpoint was written by a render with exactly `expected` settings.
    ///
    /// # Errors
    /// [`Error::Settings`] naming the first key whose value differs, is missing or is extra.
    pub fn check_settings(&self, expected: &[(String, String)], path: &Path) -> Result<()> {
        let lookup = |list: &[(String, String)], key: &str| {
            list.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone())
        };
        for (key, want) in expected {
            match lookup(&self.settings, key) {
                Some(have) if have == *want => {}
                Some(have) => {
                    return Err(Error::Settings(format!(
                        "cannot resume from {}: it was written with {key} = {have}, this render has {key} = {want}",
                        path.display()
                    )))
                }
                None => {
                    return Err(Error::Settings(format!(
                        "cannot resume from {}: it does not record {key} (this render has {key} = {want})",
                        path.display()
                    )))
                }
            }
        }
        if let Some((key, have)) = self
            .settings
            .iter()
            .find(|(k, _)| lookup(expected, k).is_none())
        {
            return Err(Error::Settings(format!(
                "cannot resume from {}: it was written with {key} = {have}, which this render does not have",
                path.display()
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn film() -> Film {
        let mut f = Film::new(5, 3);
        for k in 0..3u32 {
            use rayon::prelude::*;
            f.rows_mut().for_each(|mut row| {
                for x in 0..row.width() {
                    // Values whose f64 sums have full mantissas, and a negative zero.
                    let v = ((x * 7 + row.y * 3 + k) as f32 * 0.37).sin();
                    row.add(x, Vec3::new(v, 1.0 / 3.0, -0.0));
                }
            });
            f.finish_passes(1);
        }
        f
    }

    fn settings() -> Vec<(String, String)> {
        vec![
            ("scene".into(), "cornell-box".into()),
            ("seed".into(), "3".into()),
        ]
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let c = Checkpoint {
            settings: settings(),
            film: film(),
        };
        let back = Checkpoint::from_bytes(&c.to_bytes(), Path::new("c.ckpt")).unwrap();
        // PartialEq on f64 would call −0 and +0 equal; compare the bits.
        let bits = |f: &Film| -> Vec<u64> {
            f.sum
                .iter()
                .chain(&f.sum_sq)
                .flat_map(|v| v.to_array().map(f64::to_bits))
                .collect()
        };
        assert_eq!(bits(&back.film), bits(&c.film));
        assert_eq!(back, c);
        assert_eq!(back.film.passes(), 3);
    }

    #[test]
    fn every_truncation_and_bit_flip_is_refused_with_the_file_name() {
        let bytes = Checkpoint {
            settings: settings(),
            film: film(),
        }
        .to_bytes();
        let path = Path::new("dir/c.ckpt");
        for n in 0..bytes.len() {
            let e = Checkpoint::from_bytes(&bytes[..n], path)
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("dir/c.ckpt: not a usable radiant checkpoint"),
                "{n}: {e}"
            );
        }
        for i in (0..bytes.len()).step_by(7) {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            assert!(
                Checkpoint::from_bytes(&b, path).is_err(),
                "flip at {i} accepted"
            );
        }
    }

    #[test]
    fn other_versions_are_refused() {
        let mut bytes = Checkpoint {
            settings: vec![],
            film: Film::new(1, 1),
        }
        .to_bytes();
        bytes[8] = 1;
        let e = Checkpoint::from_bytes(&bytes, Path::new("c"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("format version 1"), "{e}");
    }

    #[test]
    fn differing_settings_are_named() {
        let c = Checkpoint {
            settings: settings(),
            film: Film::new(1, 1),
        };
        let p = Path::new("c.ckpt");
        assert!(c.check_settings(&settings(), p).is_ok());
        let mut other = settings();
        other[1].1 = "4".into();
        let e = c.check_settings(&other, p).unwrap_err().to_string();
        assert!(e.contains("seed = 3") && e.contains("seed = 4"), "{e}");
        other.push(("sampler".into(), "sobol".into()));
        other[1].1 = "3".into();
        let e = c.check_settings(&other, p).unwrap_err().to_string();
        assert!(e.contains("does not record sampler"), "{e}");
        let e = c
            .check_settings(&settings()[..1], p)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("seed = 3, which this render does not have"),
            "{e}"
        );
    }

    #[test]
    fn writing_is_atomic_and_reading_a_folder_is_an_error() {
        let dir = std::env::temp_dir().join(format!("radiant-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.ckpt");
        let c = Checkpoint {
            settings: settings(),
            film: film(),
        };
        c.write(&path).unwrap();
        c.write(&path).unwrap();
        assert_eq!(Checkpoint::read(&path).unwrap(), c);
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary left"
        );
        let e = Checkpoint::read(&dir).unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
