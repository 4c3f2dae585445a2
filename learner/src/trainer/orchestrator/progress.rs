//! The orchestrator's counters, saved with every checkpoint (`run_state.toml`) so that a resumed run
//! continues its step count, episode numbering and snapshot schedule.

use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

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

    /// The env-step count at which the next snapshot falls due.
    pub fn next_snapshot(&self, interval: u64) -> u64 {
        (self.env_steps / interval + 1) * interval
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
        };
        progress.save(dir).unwrap();
        assert_eq!(RunProgress::load(dir).unwrap(), progress);
        assert_eq!(progress.next_snapshot(1000), 2000);
    }
}
