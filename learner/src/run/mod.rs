//! A training run as a person starts it: its configuration, its folder, the `train` command that
//! wires the service and the trainer together, the local actor processes and the figures.
//!
//! * [`config`]: the run configuration (one TOML tree, defaults = the paper).
//! * [`dir`]: the run folder `runs/<name>/` and the files in it.
//! * [`train`]: `learner train`: serve, orchestrate, shut down; [`existing`]: `--resume-existing`;
//!   [`branch`]: `--branch-from`, a new run from another run's checkpoint ([`branch_point`]: the
//!   record of where it started).
//! * [`local_actors`]: actor processes started by `--local-actors N`.
//! * [`plots`]: the learning-curve figure.
//! * [`population`]: which runs can train together as one population.
//! * [`eval_csv`], [`metrics_csv`], [`pretrain_csv`], [`training_csv`]: the row structs of the
//!   run's CSV files.
//! * [`series`]: the per-step series of every evaluation round.
//! * [`export`]: `learner export-policy`, a checkpoint's actor as a policy file.

pub mod branch;
pub mod branch_point;
pub mod config;
pub mod dir;
pub mod eval_csv;
pub mod existing;
pub mod export;
pub mod local_actors;
pub mod metrics_csv;
pub mod plots;
pub mod population;
pub mod pretrain_csv;
pub mod series;
pub mod train;
pub mod training_csv;
