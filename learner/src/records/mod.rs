//! The records of a run: its configuration, its folder and the files in it. Everything above
//! (the orchestrator, `learner train`, studies, reports) reads and writes runs through these.
//!
//! * [`config`]: the run configuration (one TOML tree, defaults = the paper).
//! * [`dir`]: the run folder `runs/<name>/` and the files in it.
//! * [`eval_csv`], [`metrics_csv`], [`pretrain_csv`], [`training_csv`]: the row structs of the
//!   run's CSV files.
//! * [`series`]: the per-step series of every evaluation round.
//! * [`branch_point`]: where a branched run started.
//! * [`population`]: which runs can train together as one population.

pub mod branch_point;
pub mod config;
pub mod dir;
pub mod eval_csv;
pub mod metrics_csv;
pub mod population;
pub mod pretrain_csv;
pub mod series;
pub mod training_csv;
