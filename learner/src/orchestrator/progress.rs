//! The orchestrator's counters, saved with every checkpoint (`run_state.toml`) so that a resumed run
//! continues its step count, episode numbering and snapshot schedule.
//!
//! Two kinds of checkpoint carry them. A *snapshot* checkpoint falls on the schedule and is followed
//! by an evaluation round; if the round did not finish (`evaluated_snapshot` is not its step), the
//! resumed run evaluates it first. A *stop* checkpoint (`interrupted = true`) is written when the
//! learner is told to stop between snapshots: no round is owed for it, and the snapshot that was due
//! next (`next_snapshot_step`) is still due, even if the step count already reached it.

use std::collections::VecDeque;
use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::records::config::ScheduleConfig;

/// Training episodes whose mean reward the metrics average.
const RECENT_EPISODES: usize = 20;

/// Where a run stands.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunProgress {
    /// Online environment steps committed to the replay buffer.
    pub env_steps: u64,
    /// Policy version last broadcast (0 = none).
    pub policy_version: u64,
    /// Training episodes handed out so far (numbering of their seeds); in deterministic mode the
    /// rounds in the replay buffer (`super::schedule`).
    pub training_episodes: u64,
    /// Whether the demonstrations were collected (and pretraining done).
    pub pretrained: bool,
    /// Env-step count of the newest snapshot whose evaluation round completed (`None` = none yet).
    pub evaluated_snapshot: Option<u64>,
    /// Whether the reference controllers were evaluated.
    pub references_evaluated: bool,
    /// Whether they were evaluated on the whole grid (`schedule.full_evaluation_steps`: a run
    /// whose first rounds cover a subset evaluates them again at its first whole-grid round).
    #[serde(default)]
    pub references_on_full_grid: bool,
    /// Written on a stop signal, between snapshots: not a snapshot, so no evaluation round is owed.
    #[serde(default)]
    pub interrupted: bool,
    /// Env-step count at which the next snapshot falls due (`None`: the next multiple of the
    /// interval, as for a run that has not reached its first snapshot).
    #[serde(default)]
    pub next_snapshot_step: Option<u64>,
    /// Mean per-step reward of the last [`RECENT_EPISODES`] training episodes (the metrics'
    /// `charts_mean_episode_reward`), kept so that a resumed run logs what the uninterrupted one
    /// would.
    #[serde(default)]
    pub recent_rewards: VecDeque<f64>,
    /// Sum of the rewards of every online step in the buffer (`training.csv`'s cumulative mean is
    /// it over `env_steps`).
    #[serde(default)]
    pub reward_sum: f64,
    /// Deterministic mode: the policy versions the checkpoint keeps beside the networks
    /// (`policy_v<N>.safetensors`), for the episodes not yet in the replay buffer that must run
    /// them (`super::deterministic`).
    #[serde(default)]
    pub kept_policies: Vec<KeptPolicy>,
    /// Set in the checkpoint a branched run started from: the parent and the branch point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub branched_from: Option<crate::records::branch_point::BranchPoint>,
}

/// A policy version kept in a checkpoint folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeptPolicy {
    /// Its version.
    pub version: u64,
    /// The learner's updates behind it.
    pub learner_step: u64,
}

impl RunProgress {
    /// Writes `run_state.toml` into a checkpoint folder.
    pub fn save(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join("run_state.toml");
        std::fs::write(&path, toml::to_string(self)?)
            .with_context(|| format!("writing {}", path.display()))
    }

    /// Reads `run_state.toml` from a checkpoint folder.
    pub fn load(dir: &Path) -> anyhow::Result<Self> {
        let path = dir.join("run_state.toml");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))
    }

    /// The env-step count at which the next snapshot falls due under `schedule`.
    pub fn next_snapshot(&self, schedule: &ScheduleConfig) -> u64 {
        self.next_snapshot_step
            .unwrap_or_else(|| schedule.snapshot_after(self.env_steps))
    }

    /// Keeps the mean per-step reward of a training episode for the metrics.
    pub fn record_episode_reward(&mut self, mean_reward: f64) {
        if self.recent_rewards.len() == RECENT_EPISODES {
            self.recent_rewards.pop_front();
        }
        self.recent_rewards.push_back(mean_reward);
    }

    /// The mean over the recent training episodes (NaN before the first).
    pub fn mean_recent_reward(&self) -> f64 {
        if self.recent_rewards.is_empty() {
            f64::NAN
        } else {
            self.recent_rewards.iter().sum::<f64>() / self.recent_rewards.len() as f64
        }
    }

    /// Whether this is a snapshot checkpoint whose evaluation round never finished.
    pub fn round_owed(&self) -> bool {
        !self.interrupted && self.env_steps > 0 && self.evaluated_snapshot != Some(self.env_steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_round_trips_and_schedules_snapshots() {
        let dir_tmp = tempfile::tempdir().unwrap();
        let dir = dir_tmp.path();
        let progress = RunProgress {
            env_steps: 1234,
            policy_version: 5,
            training_episodes: 9,
            pretrained: true,
            evaluated_snapshot: Some(1000),
            references_evaluated: true,
            references_on_full_grid: true,
            interrupted: false,
            next_snapshot_step: None,
            recent_rewards: [0.25, -0.125].into(),
            reward_sum: -3.5,
            kept_policies: vec![KeptPolicy {
                version: 4,
                learner_step: 30,
            }],
            branched_from: None,
        };
        progress.save(dir).unwrap();
        assert_eq!(RunProgress::load(dir).unwrap(), progress);
        let schedule = ScheduleConfig {
            snapshot_interval_steps: 1000,
            ..Default::default()
        };
        assert_eq!(progress.next_snapshot(&schedule), 2000);
        assert!(
            progress.round_owed(),
            "the round of step 1234 never finished"
        );
        // A stop checkpoint past a due snapshot owes no round of its own and keeps the due one.
        let stopped = RunProgress {
            interrupted: true,
            next_snapshot_step: Some(1000),
            ..progress
        };
        stopped.save(dir).unwrap();
        let loaded = RunProgress::load(dir).unwrap();
        assert_eq!(loaded, stopped);
        assert!(!loaded.round_owed());
        assert_eq!(loaded.next_snapshot(&schedule), 1000);
        // Files written before these fields existed still load.
        std::fs::write(
            dir.join("run_state.toml"),
            "env_steps = 10\npolicy_version = 1\ntraining_episodes = 1\npretrained = true\nreferences_evaluated = false\n",
        )
        .unwrap();
        let old = RunProgress::load(dir).unwrap();
        assert!(!old.interrupted && old.next_snapshot_step.is_none());
    }
}
