//! A training run as a person starts it: the `train` command that wires the service and the
//! orchestrator together, resuming and branching, the local actor processes and the export.
//!
//! * [`train`]: `learner train`: serve, orchestrate, shut down; [`existing`]: `--resume-existing`;
//!   [`branch`]: `--branch-from`, a new run from another run's checkpoint.
//! * [`run_state`]: where a run's folder stands (fresh, interrupted, finished).
//! * [`local_actors`]: actor processes started by `--local-actors N`.
//! * [`export`]: `learner export-policy`, a checkpoint's actor as a policy file.

pub mod branch;
pub mod existing;
pub mod export;
pub mod local_actors;
pub mod run_state;
pub mod train;
