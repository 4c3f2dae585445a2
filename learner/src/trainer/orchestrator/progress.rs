//! The orchestrator's counters, saved with every checkpoint (`run_state.toml`) so that a resumed run
//! continues its step count, episode numbering and snapshot schedule.
//!
//! Two kinds of checkpoint carry them. A *snapshot* checkpoint falls on the schedule and is followed
//! by an evaluation round; if the round did not finish (`evaluated_snapshot` is not its step), the
//! resumed run evaluates it first. A *stop* checkpoint (`interrupted = true`) is written when the
//! learner is told to stop between snapshots: no round is owed for it, and the snapshot that was due
//! next (`next_snapshot_step`) is still due, even if the step count already reached it.

use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::run::config::ScheduleConfig;

/// Where a run stands.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunProgress {
    /// Online environment steps committed to the replay buffer.
    pub env_steps: u64,
    /// Policy version last broadcast (0 = none).
    pub policy_version: u64,
    /// Training episodes handed out so far (numbering of their seeds).
    pub training_episodes: u64,
    /// Whether the demonstrations were collected (and pretraining done).
    pub pretrained: bool,
    /// Env-step count of the newest snapshot whose evaluation round completed (`None` = none yet).
    pub evaluated_snapshot: Option<u64>,
    /// Whether the reference controllers were evaluated.
    pub references_evaluated: bool,
    /// Written on a stop signal, between snapshots: not a snapshot, so no evaluation round is owed.
    #[serde(default)]
    pub interrupted: bool,
    /// Env-step count at which the next snapshot falls due (`None`: the next multiple of the
    /// interval, as for a run that has not reached its first snapshot).
    #[serde(default)]
    pub next_snapshot_step: Option<u64>,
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
            interrupted: false,
            next_snapshot_step: None,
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
