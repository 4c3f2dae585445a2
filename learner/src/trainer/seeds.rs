//! Stable seeds: every random stream of a run derives from a seed and a stable id, so a run is
//! reproducible and any episode can be re-simulated from its id alone.
//!
//! * The agent's streams (network initialisation and update noise, replay sampling, the BC splits
//!   and shuffles) and the training and demonstration episodes derive from the **run seed**.
//! * Evaluation episodes derive from the **environment seed** `env.boxes.seed`, like the box
//!   libraries: every run of a study meets the same evaluation conditions, so the reference
//!   controllers' results are shared and the runs' gains compare directly. The policy's sampled
//!   actions in those episodes still differ per run (the actor mixes the run seed in).

use common::seeds::mix64;

/// Stream tags keep the seeds of different kinds of episodes apart.
const EXPERT_STREAM: u64 = 0x45_58_50_45_52_54; // "EXPERT"
const TRAINING_STREAM: u64 = 0x54_52_41_49_4e; // "TRAIN"
const EVALUATION_STREAM: u64 = 0x45_56_41_4c; // "EVAL"
const LABELLING_STREAM: u64 = 0x44_41_47_47_45_52; // "DAGGER"

/// The agent's random streams; each gets its own seed from the run seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgentStream {
    /// Network initialisation and the noise of the SAC updates.
    Networks,
    /// Replay-buffer sampling.
    Replay,
    /// Train/validation split and shuffles of the policy's behaviour cloning.
    PolicyBc,
    /// Train/validation split and shuffles of the critics' return regression.
    CriticBc,
    /// Draws of demonstration rows during fine-tuning (`[finetune]`).
    Demos,
}

impl AgentStream {
    fn tag(self) -> u64 {
        match self {
            AgentStream::Networks => 0x4e_45_54, // "NET"
            AgentStream::Replay => 0x52_45_50,   // "REP"
            AgentStream::PolicyBc => 0x42_43_41, // "BCA"
            AgentStream::CriticBc => 0x42_43_43, // "BCC"
            AgentStream::Demos => 0x44_45_4d,    // "DEM"
        }
    }
}

/// Seed of an agent stream: the run seed mixed with the stream and the per-stream seed of the
/// config (default 0), which picks another stream for the same run seed. It is kept below 2⁶³:
/// checkpoints store it in TOML, whose integers are signed 64-bit.
pub fn agent_stream_seed(run_seed: u64, stream: AgentStream, configured: u64) -> u64 {
    derive(run_seed, stream.tag(), configured) >> 1
}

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

/// Seed of the `index`-th labelling episode of DAgger round `round` (rounds apart by 2³²
/// episodes: no round has that many).
pub fn labelling_episode_seed(run_seed: u64, round: u64, index: u64) -> u64 {
    derive(run_seed, LABELLING_STREAM, (round << 32) | index)
}

/// Seed of evaluation case `case_index` from the environment seed `env.boxes.seed` (the same for
/// every snapshot, controller and run of a study, so that all of them face identical conditions).
pub fn evaluation_episode_seed(env_seed: u64, case_index: u64) -> u64 {
    derive(env_seed, EVALUATION_STREAM, case_index)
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

    #[test]
    fn agent_streams_follow_the_run_seed_and_stay_apart() {
        let streams = [
            AgentStream::Networks,
            AgentStream::Replay,
            AgentStream::PolicyBc,
            AgentStream::CriticBc,
        ];
        let seeds: std::collections::HashSet<u64> = streams
            .iter()
            .flat_map(|s| [1, 2].map(|run| agent_stream_seed(run, *s, 0)))
            .collect();
        assert_eq!(
            seeds.len(),
            8,
            "every (run seed, stream) pair has its own seed"
        );
        assert!(
            seeds.iter().all(|s| *s <= i64::MAX as u64),
            "TOML can store them"
        );
        assert_ne!(
            agent_stream_seed(1, AgentStream::Replay, 0),
            agent_stream_seed(1, AgentStream::Replay, 1)
        );
    }
}
