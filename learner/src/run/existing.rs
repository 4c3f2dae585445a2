//! `learner train --resume-existing`: start the run, or continue it if its folder already holds
//! one. A container restarted with the same command line (`docker compose restart learner`, a
//! rescheduled Kubernetes pod) thus resumes from its newest checkpoint instead of refusing to
//! start, and a finished run is left as it is.

use std::path::PathBuf;

use crate::records::config::RunConfig;
use crate::run::run_state::{run_state, RunState};

/// What `--resume-existing` does with the run the config names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Existing {
    /// No checkpoint yet: start it (demonstrations already written are reused).
    Start,
    /// It has a checkpoint and has not finished: continue it from this folder.
    Resume(PathBuf),
    /// Its last snapshot is saved and evaluated: nothing to do.
    Finished(PathBuf),
}

/// Where the run of `config` (the embedded quick config without one) under `runs_dir` stands.
pub fn existing_run(
    config: Option<&std::path::Path>,
    runs_dir: &std::path::Path,
) -> anyhow::Result<Existing> {
    let config = match config {
        Some(path) => RunConfig::from_file(path)?,
        None => RunConfig::quick(),
    };
    let root = runs_dir.join(&config.name);
    Ok(match run_state(&root, config.schedule.total_env_steps)? {
        RunState::Fresh => Existing::Start,
        RunState::Interrupted { .. } => Existing::Resume(root),
        RunState::Finished => Existing::Finished(root),
    })
}
