//! The policy weight file: versioned, named, little-endian f32 tensors.
//!
//! # Format version 1 (all integers and floats little-endian)
//! ```text
//! magic           8 bytes   "WFPOLICY"
//! format_version  u32       1
//! tensor_count    u32
//! tensor_count times:
//!   name_len      u32       then name_len bytes of UTF-8 name
//!   ndim          u32       then ndim × u64 dimensions
//!   data          f32       product(dimensions) values, row-major
//! ```
//! Tensors: `hidden.{k}.weight` `[out, in]` and `hidden.{k}.bias` `[out]` for k = 0, 1, …;
//! `mean.weight` `[act, h]`, `mean.bias` `[act]`, `log_std.weight` `[act, h]`, `log_std.bias` `[act]`,
//! and `log_std_bounds` `[2]` = (min, max). A missing tensor, a wrong shape or a truncated file is an
//! error that names the file and the tensor.

use std::io::{Read, Write};
use std::path::Path;

/// First bytes of every policy weight file.
pub const POLICY_MAGIC: &[u8; 8] = b"WFPOLICY";
/// The weight-file format version this crate writes and reads.
pub const POLICY_FORMAT_VERSION: u32 = 1;

/// Why a weight file or tensor set could not become a policy.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The file could not be opened, read or written.
    #[error("policy file {path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        error: std::io::Error,
    },
    /// The content is not a valid weight file or not a valid policy.
    #[error("policy file {path}: {reason}")]
    Format {
        /// The file (or `<memory>`).
        path: String,
        /// What is wrong, naming the tensor where one is at fault.
        reason: String,
    },
    /// Named tensors that do not form a policy network (a missing or misshapen tensor).
    #[error("{0}")]
    Network(String),
}

/// One named row-major f32 tensor of a weight file.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedTensor {
    /// The tensor's name, e.g. `hidden.0.weight`.
    pub name: String,
    /// Its dimensions, outermost first.
    pub shape: Vec<usize>,
    /// Its values, row-major; `data.len()` is the product of `shape`.
    pub data: Vec<f32>,
}

/// Writes `tensors` as a version-1 weight file.
pub fn write_weights(path: &Path, tensors: &[NamedTensor]) -> Result<(), PolicyError> {
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(&encode_weights(tensors)))
        .map_err(|error| PolicyError::Io {
            path: path.display().to_string(),
            error,
        })
}

/// Encodes `tensors` in the version-1 weight format: the bytes of a weight file, also sent as
/// `PolicyWeights.weights` on the wire.
pub fn encode_weights(tensors: &[NamedTensor]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(POLICY_MAGIC);
    out.extend_from_slice(&POLICY_FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(tensors.len() as u32).to_le_bytes());
    for t in tensors {
        assert_eq!(
            t.data.len(),
            t.shape.iter().product::<usize>(),
            "tensor {}",
            t.name
        );
        out.extend_from_slice(&(t.name.len() as u32).to_le_bytes());
        out.extend_from_slice(t.name.as_bytes());
        out.extend_from_slice(&(t.shape.len() as u32).to_le_bytes());
        for &d in &t.shape {
            out.extend_from_slice(&(d as u64).to_le_bytes());
        }
        for v in &t.data {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Reads a weight file written by [`write_weights`].
pub fn read_weights(path: &Path) -> Result<Vec<NamedTensor>, PolicyError> {
    let name = path.display().to_string();
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|error| PolicyError::Io {
            path: name.clone(),
            error,
        })?;
    decode_weights(&bytes, &name)
}

/// Decodes the bytes of a version-1 weight file; `origin` names them in errors (a path, or e.g.
/// "broadcast weights").
pub fn decode_weights(bytes: &[u8], origin: &str) -> Result<Vec<NamedTensor>, PolicyError> {
    let fail = |reason: String| PolicyError::Format {
        path: origin.to_string(),
        reason,
    };
    let mut rd = ByteReader {
        bytes,
        pos: 0,
        origin,
    };
    if rd.take(8, "magic").ok() != Some(POLICY_MAGIC.as_slice()) {
        return Err(fail(
            "not a policy weight file (magic \"WFPOLICY\" missing)".into(),
        ));
    }
    let version = rd.u32("format version")?;
    if version != POLICY_FORMAT_VERSION {
        return Err(fail(format!(
            "format version {version}, this build reads {POLICY_FORMAT_VERSION}"
        )));
    }
    let count = rd.u32("tensor count")?;
    let mut tensors = Vec::with_capacity(count as usize);
    for index in 0..count {
        let what = format!("tensor #{index}");
        let len = rd.u32(&what)? as usize;
        let raw = rd.take(len, &what)?;
        let tname = String::from_utf8(raw.to_vec())
            .map_err(|_| fail(format!("{what}: name is not UTF-8")))?;
        let ndim = rd.u32(&tname)?;
        let mut shape = Vec::with_capacity(ndim as usize);
        for _ in 0..ndim {
            let raw = rd.take(8, &tname)?;
            shape.push(u64::from_le_bytes(raw.try_into().expect("8 bytes")) as usize);
        }
        let numel: usize = shape.iter().product();
        let raw = rd.take(numel * 4, &tname)?;
        let data = raw
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        tensors.push(NamedTensor {
            name: tname,
            shape,
            data,
        });
    }
    if rd.pos != bytes.len() {
        return Err(fail(format!(
            "{} trailing bytes after the last tensor",
            bytes.len() - rd.pos
        )));
    }
    Ok(tensors)
}

/// A little-endian cursor whose errors say which item of which file ran past the end.
struct ByteReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    origin: &'a str,
}

impl<'a> ByteReader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], PolicyError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| PolicyError::Format {
            path: self.origin.to_string(),
            reason: format!("{what}: file ends early (truncated)"),
        })?;
        let slice = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(slice)
    }

    fn u32(&mut self, what: &str) -> Result<u32, PolicyError> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().expect("4 bytes"),
        ))
    }
}
