//! Storage of one velocity component: an owned vector or a read-only memory map of a file of
//! little-endian `f32` (the HAWC2 layout, see [`super::hawc2`]).

use memmap2::Mmap;

use super::error::TurbulenceError;

/// The samples of one component, `N1·N2·N3` values with z fastest and x slowest.
#[derive(Debug)]
pub enum Samples {
    /// Generated in memory.
    Owned(Vec<f32>),
    /// Mapped read-only from a file whose length and alignment were checked by [`Samples::mapped`].
    Mapped(Mmap),
}

impl Samples {
    /// Wraps a memory map of little-endian `f32` values; errors if its length is not a multiple
    /// of 4 bytes or the host is big-endian (then the caller decodes the file instead).
    pub fn mapped(map: Mmap) -> Result<Self, TurbulenceError> {
        let unmappable = |reason: String| Err(TurbulenceError::Unmappable(reason));
        if !cfg!(target_endian = "little") {
            return unmappable(
                "memory-mapping little-endian f32 needs a little-endian host".into(),
            );
        }
        if !map.len().is_multiple_of(4) {
            return unmappable(format!(
                "mapped length {} is not a multiple of 4 bytes",
                map.len()
            ));
        }
        if map.as_ptr().align_offset(std::mem::align_of::<f32>()) != 0 {
            return unmappable("memory map is not 4-byte aligned".into());
        }
        Ok(Self::Mapped(map))
    }

    /// The values as a slice.
    pub fn as_slice(&self) -> &[f32] {
        match self {
            Self::Owned(v) => v,
            // SAFETY: `mapped` checked 4-byte alignment, a length that is a multiple of 4 and a
            // little-endian host; every bit pattern is a valid f32; the map is read-only and lives
            // as long as `self`.
            Self::Mapped(m) => unsafe {
                std::slice::from_raw_parts(m.as_ptr().cast::<f32>(), m.len() / 4)
            },
        }
    }

    /// Whether the samples live in a memory map rather than on the heap.
    pub fn is_mapped(&self) -> bool {
        matches!(self, Self::Mapped(_))
    }
}
