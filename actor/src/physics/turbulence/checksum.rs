//! Checksum of a component's samples, to verify a cached box on every hit
//! (docs/physics/mann-boxes.md, "Box library and cache"; the box library of [`super::library`]).
//!
//! The samples are cut into fixed chunks of 2^16 values; each chunk is folded over its f32 bit
//! patterns with a 64-bit multiply-xorshift mix, and the chunk hashes are combined in order. The
//! value depends only on the data, not on the number of threads.

use rayon::prelude::*;

const CHUNK: usize = 1 << 16;
const K: u64 = 0x9E37_79B9_7F4A_7C15;

fn mix(h: u64, x: u64) -> u64 {
    let h = (h ^ x).wrapping_mul(K);
    h ^ (h >> 29)
}

/// 64-bit checksum of the bit patterns of `values`.
pub fn checksum(values: &[f32]) -> u64 {
    let chunk_hashes: Vec<u64> = values
        .par_chunks(CHUNK)
        .map(|c| {
            c.iter()
                .fold(c.len() as u64, |h, v| mix(h, u64::from(v.to_bits())))
        })
        .collect();
    chunk_hashes
        .iter()
        .fold(values.len() as u64, |h, &c| mix(h, c))
}

/// The checksum as 16 lowercase hex digits, as stored in box metadata.
pub fn checksum_hex(values: &[f32]) -> String {
    format!("{:016x}", checksum(values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_flipped_bit_changes_the_checksum() {
        let mut v: Vec<f32> = (0..200_000).map(|i| (i as f32 * 0.37).sin()).collect();
        let before = checksum(&v);
        v[123_456] = f32::from_bits(v[123_456].to_bits() ^ 1);
        assert_ne!(before, checksum(&v));
    }
}
