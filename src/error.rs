//! The one error type of the library.
//!
//! Every message names what was read (file, line where known) and what was expected, so the CLI can
//! print it as it is, without a backtrace. Nothing in the library panics on input: a bad scene, a bad
//! number or a failed Embree call comes back as an [`Error`].

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input a problem sits: a file and, where known, a 1-based line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file that was read (or a name such as `<embedded cornell-box>/scene.toml`).
    pub path: PathBuf,
    /// 1-based line number, when the parser knows it.
    pub line: Option<usize>,
}

impl Location {
    /// A location in `path`, at `line` when known.
    pub fn new(path: impl AsRef<Path>, line: Option<usize>) -> Self {
        Location {
            path: path.as_ref().to_path_buf(),
            line,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{}", self.path.display(), line),
            None => write!(f, "{}", self.path.display()),
        }
    }
}

/// Everything that can go wrong in radiant.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// What was being done ("cannot read", "cannot create", …).
        action: &'static str,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// An input file was read but its content is wrong.
    #[error("{location}: {message}")]
    Parse {
        /// Where the problem is.
        location: Location,
        /// What was found and what was expected.
        message: String,
    },
    /// The scene as a whole cannot be rendered (no emitter, no geometry, …).
    #[error("scene: {0}")]
    Scene(String),
    /// A render setting is out of range or inconsistent.
    #[error("settings: {0}")]
    Settings(String),
    /// Embree reported an error (device creation, buffers, commit).
    #[error("embree: {0}")]
    Embree(String),
    /// An image could not be encoded.
    #[error("{path}: cannot write image: {message}")]
    Image {
        /// The output file.
        path: PathBuf,
        /// The encoder's reason.
        message: String,
    },
}

impl Error {
    /// A parse error at `path:line`.
    pub fn parse(path: impl AsRef<Path>, line: Option<usize>, message: impl Into<String>) -> Self {
        Error::Parse {
            location: Location::new(path, line),
            message: message.into(),
        }
    }

    /// An I/O error on `path` while doing `action`.
    pub fn io(path: impl AsRef<Path>, action: &'static str, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            action,
            source,
        }
    }
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
