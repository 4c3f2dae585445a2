//! What can go wrong with a turbulence box: its spec, its grid, its files and the cache.

use std::path::PathBuf;

/// Why a box could not be generated, read, written or taken from the cache.
#[derive(Debug, thiserror::Error)]
pub enum TurbulenceError {
    /// A field of the box spec is out of range.
    #[error("box spec: {field} {reason}")]
    Spec {
        /// The field, e.g. `mann.l_m` or `dx_m[1]`.
        field: String,
        /// What is wrong with its value.
        reason: String,
    },
    /// The grid or the samples of an assembled box do not fit together.
    #[error("box: {0}")]
    Grid(String),
    /// The generated field cannot be scaled to the target TI.
    #[error("generated box has zero u variance; cannot scale to TI")]
    ZeroVariance,
    /// The box does not record the target TI and wind speed it was generated for.
    #[error("box records no target TI and wind speed, cannot rescale it")]
    NoReference,
    /// A memory map cannot be used as little-endian `f32` samples.
    #[error("{0}")]
    Unmappable(String),
    /// A file or folder operation failed.
    #[error("{}: {action}: {error}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done ("cannot open", "write failed", ...).
        action: &'static str,
        /// The I/O error.
        error: std::io::Error,
    },
    /// `box.json` is not valid box metadata.
    #[error("{}: line {}: {error}", path.display(), error.line())]
    Meta {
        /// The metadata file.
        path: PathBuf,
        /// The JSON error.
        error: serde_json::Error,
    },
    /// A box file has the wrong size, a bad value or a wrong checksum.
    #[error("{}: {reason}", path.display())]
    File {
        /// The file (or the box folder).
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A cache entry records other parameters than the ones asked for.
    #[error("recorded parameters {recorded} differ from {expected}")]
    SpecMismatch {
        /// The spec recorded in the entry's `box.json` (debug form).
        recorded: String,
        /// The spec asked for (debug form).
        expected: String,
    },
    /// A cache entry does not verify and the policy says not to regenerate it.
    #[error("cache entry {} does not verify: {reason} (delete it to regenerate)", dir.display())]
    CacheMismatch {
        /// The entry.
        dir: PathBuf,
        /// Why it does not verify.
        reason: Box<TurbulenceError>,
    },
}

impl TurbulenceError {
    /// An I/O failure while doing `action` on `path`.
    pub fn io(
        path: impl Into<PathBuf>,
        action: &'static str,
    ) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |error| Self::Io {
            path,
            action,
            error,
        }
    }
}
