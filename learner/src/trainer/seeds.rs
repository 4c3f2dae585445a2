//! Stable seeds: every random stream of a run derives from the run seed and a stable id, so a run
//! is reproducible and any episode can be re-simulated from its id alone.

use common::seeds::mix64;

/// Stream tags keep the seeds of different kinds of episodes apart.
const EXPERT_STREAM: u64 = 0x45_58_50_45_52_54; // "EXPERT"
const TRAINING_STREAM: u64 = 0x54_52_41_49_4e; // "TRAIN"
const EVALUATION_STREAM: u64 = 0x45_56_41_4c; // "EVAL"

fn derive(run_seed: u64, stream: u64, index: u64) -> u64 {
    mix64(mix64(run_seed ^ mix64(stream)).wrapping_add(index))
}

/// Seed of the `index`-th demonstration episode.
pub fn expert_episode_seed(run_seed: u64, index: u64) -> u64 {
    derive(run_seed, EXPERT_STREAM, index)
}

/// Seed of the `index`-th training episode.
pub fn training_episode_seed(run_seed: u64, index: u64) -> u64 {
    derive(run_seed, TRAINING_STREAM, index)
}

/// Seed of evaluation case `case_index` (the same for every snapshot and controller, so that all
/// of them face identical conditions).
pub fn evaluation_episode_seed(run_seed: u64, case_index: u64) -> u64 {
    derive(run_seed, EVALUATION_STREAM, case_index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_stable_and_distinct_across_streams() {
        assert_eq!(training_episode_seed(7, 3), training_episode_seed(7, 3));
        assert_ne!(training_episode_seed(7, 3), training_episode_seed(7, 4));
        assert_ne!(training_episode_seed(7, 3), expert_episode_seed(7, 3));
        assert_ne!(training_episode_seed(7, 3), training_episode_seed(8, 3));
        assert_ne!(evaluation_episode_seed(7, 0), expert_episode_seed(7, 0));
    }
}
