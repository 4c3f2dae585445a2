//! The record of where a branched run started (`learner train --branch-from`,
//! [`crate::run::branch`]): kept apart so that the config and the run's progress, which both
//! carry it, need nothing else of branching.

use serde::{Deserialize, Serialize};

/// Where a branched run came from (`[branch]` in its `config.toml`, `branched_from` in the
/// `run_state.toml` of the checkpoint it started from).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BranchPoint {
    /// The parent run's folder.
    pub parent: String,
    /// The parent's checkpoint folder name, e.g. `step_20000`.
    pub checkpoint: String,
    /// Online environment steps at the branch point.
    pub env_steps: u64,
    /// Gradient updates at the branch point.
    pub updates: u64,
}
