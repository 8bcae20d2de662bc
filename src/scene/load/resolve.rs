//! One way to read every input file, so that the embedded scenes and scenes on disk go through
//! the same parsing code.
//!
//! A [`Resolver`] maps a path *relative to the scene folder* (a mesh named in scene.toml, an MTL
//! named by an OBJ) to its text, and names it for error messages. [`DiskResolver`] reads the
//! folder on disk; [`MapResolver`] serves a fixed table of (path, text) pairs — the Cornell box
//! embedded with `include_str!`, or strings built by tests.
//!
//! Text must be UTF-8; invalid bytes are an error at the line where they occur, rather than a
//! lossy replacement that would make a bad number look like a different one.

use crate::error::{Error, Result};
use std::path::{Component, Path, PathBuf};

/// A source of scene files.
pub(crate) trait Resolver {
    /// The name used for `relative` in messages and [`super::LoadStats::files_read`].
    fn display_path(&self, relative: &Path) -> PathBuf;
    /// The bytes of `relative`.
    fn read_bytes(&self, relative: &Path) -> Result<Vec<u8>>;

    /// The UTF-8 text of `relative`.
    fn read_text(&self, relative: &Path) -> Result<String> {
        let bytes = self.read_bytes(relative)?;
        String::from_utf8(bytes).map_err(|e| {
            let valid = e.utf8_error().valid_up_to();
            let bytes = e.as_bytes();
            let line = 1 + bytes[..valid].iter().filter(|&&b| b == b'\n').count();
            Error::parse(
                self.display_path(relative),
                Some(line),
                format!("invalid UTF-8 at byte {valid}; expected a text file"),
            )
        })
    }
}

/// Files under a folder on disk.
pub(crate) struct DiskResolver {
    /// The scene folder (relative paths are joined to it).
    pub root: PathBuf,
}

impl Resolver for DiskResolver {
    fn display_path(&self, relative: &Path) -> PathBuf {
        self.root.join(relative)
    }

    fn read_bytes(&self, relative: &Path) -> Result<Vec<u8>> {
        let path = self.display_path(relative);
        // A folder gives a platform-dependent error from read(); say plainly what is wrong.
        if path.is_dir() {
            return Err(Error::io(
                &path,
                "cannot read",
                std::io::Error::other("is a directory, expected a file"),
            ));
        }
        std::fs::read(&path).map_err(|e| Error::io(&path, "cannot read", e))
    }
}

/// Files served from memory: `(relative path, text)` pairs, named `root/relative` in messages.
pub(crate) struct MapResolver {
    /// Prefix for messages, e.g. `<embedded>/cornell-box`.
    pub root: PathBuf,
    /// The files.
    pub files: Vec<(PathBuf, String)>,
}

/// `a/./b/../c` → `a/c`, so that lookups in a [`MapResolver`] do not depend on spelling.
fn normalise(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

impl Resolver for MapResolver {
    fn display_path(&self, relative: &Path) -> PathBuf {
        self.root.join(relative)
    }

    fn read_bytes(&self, relative: &Path) -> Result<Vec<u8>> {
        let wanted = normalise(relative);
        self.files
            .iter()
            .find(|(p, _)| normalise(p) == wanted)
            .map(|(_, text)| text.clone().into_bytes())
            .ok_or_else(|| {
                Error::io(
                    self.display_path(relative),
                    "cannot read",
                    std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_utf8_is_reported_at_its_line() {
        let r = MapResolver {
            root: "mem".into(),
            files: vec![],
        };
        struct Bytes(MapResolver);
        impl Resolver for Bytes {
            fn display_path(&self, p: &Path) -> PathBuf {
                self.0.display_path(p)
            }
            fn read_bytes(&self, _: &Path) -> Result<Vec<u8>> {
                Ok(b"a\nb\n\xff\n".to_vec())
            }
        }
        let err = Bytes(r)
            .read_text(Path::new("x.mtl"))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("mem/x.mtl:3: invalid UTF-8"), "{err}");
    }

    #[test]
    fn map_resolver_normalises_paths() {
        let r = MapResolver {
            root: "mem".into(),
            files: vec![("a/b.obj".into(), "x".into())],
        };
        assert_eq!(r.read_text(Path::new("a/./c/../b.obj")).unwrap(), "x");
        assert!(r.read_text(Path::new("b.obj")).is_err());
    }
}
