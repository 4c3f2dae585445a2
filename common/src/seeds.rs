//! Seed mixing shared by every crate: a run is reproducible because every random stream is seeded
//! from the run seed and a stable id (actor, episode, box) through these functions.
//!
//! Both are SplitMix64 (Steele, Lea & Flood 2014): [`mix64`] is its output finaliser, a bijective
//! 64-bit mix with full avalanche; [`splitmix64`] is one whole generator step (add the golden-ratio
//! increment, then finalise).

/// The golden-ratio increment of SplitMix64, `⌊2⁶⁴/φ⌋`.
pub const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 finaliser of `z`.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One SplitMix64 step from state `x`: `mix64(x + γ)`.
pub fn splitmix64(x: u64) -> u64 {
    mix64(x.wrapping_add(GOLDEN_GAMMA))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_splitmix64_sequence() {
        // First outputs of SplitMix64 seeded with 0 (state advanced by γ each step).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(GOLDEN_GAMMA), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn mix64_is_a_bijection_on_a_sample() {
        let outputs: std::collections::HashSet<u64> = (0..10_000).map(mix64).collect();
        assert_eq!(outputs.len(), 10_000);
    }
}
