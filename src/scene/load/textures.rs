//! The scene's textures, loaded once per (file, encoding) through the scene's resolver, with
//! their memory checked before they are decoded.
//!
//! Every file is read, its header's size checked against the memory left ([`crate::limits`]:
//! this texture at its decoded size; those loaded before it are already resident, so the
//! available memory has shrunk by them), and only then decoded.
//! A file named by two materials is decoded once. Errors name the statement that asked for the
//! texture (MTL file and line, or the glTF file and image).

use super::resolve::Resolver;
use crate::error::{Error, Location, Result};
use crate::limits;
use crate::texture::{self, Encoding, Texture};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Textures loaded so far.
#[derive(Default)]
pub(crate) struct TextureTable {
    pub textures: Vec<Texture>,
    by_file: HashMap<(PathBuf, bool), u32>,
    /// Bytes of texels held.
    pub bytes: u64,
}

impl TextureTable {
    /// The index of `relative` (resolved by `resolver`) decoded with `encoding`, loading it on
    /// first use; `at` is the statement that names it, for messages.
    pub fn load(
        &mut self,
        resolver: &dyn Resolver,
        relative: &Path,
        encoding: Encoding,
        at: &Location,
    ) -> Result<u32> {
        let key = (relative.to_path_buf(), encoding == Encoding::Colour);
        if let Some(&i) = self.by_file.get(&key) {
            return Ok(i);
        }
        let shown = resolver.display_path(relative);
        let fail = |message: String| {
            Error::parse(
                &at.path,
                at.line,
                format!("texture {}: {message}", shown.display()),
            )
        };
        let bytes = resolver.read_bytes(relative).map_err(|e| match e {
            Error::Io { source, .. } => fail(format!("cannot read: {source}")),
            other => other,
        })?;
        let name = relative.to_string_lossy();
        let index = self.add_encoded(&bytes, &name, encoding).map_err(fail)?;
        self.by_file.insert(key, index);
        Ok(index)
    }

    /// Decodes `bytes` (named `name`) and adds it, after the memory check.
    pub fn add_encoded(
        &mut self,
        bytes: &[u8],
        name: &str,
        encoding: Encoding,
    ) -> std::result::Result<u32, String> {
        let (w, h) = texture::dimensions(bytes, name)?;
        self.check_memory(w, h)?;
        let t = Texture::decode(bytes, name, encoding)?;
        Ok(self.add(t))
    }

    /// Refuses a `w` × `h` texture that would not fit next to those loaded so far.
    pub fn check_memory(&self, w: u32, h: u32) -> std::result::Result<(), String> {
        let estimate = limits::MemoryEstimate {
            parts: vec![("texels".into(), texture::decoded_bytes_at_most(w, h))],
        };
        limits::check(
            &format!("a {w}x{h} texture"),
            &estimate,
            limits::available_memory().as_ref(),
            "use smaller textures",
        )
        .map_err(|e| e.to_string())
    }

    /// Adds a decoded texture.
    pub fn add(&mut self, t: Texture) -> u32 {
        self.bytes += t.bytes();
        self.textures.push(t);
        (self.textures.len() - 1) as u32
    }
}
