//! Where a run's folder stands (fresh, interrupted, finished), read from its newest checkpoint's
//! progress record or, for a run kept with its results only, from its `eval.csv`: what
//! `learner train --resume-existing` and `learner study` decide from.

use std::path::Path;

use anyhow::Context;

use crate::orchestrator::progress::RunProgress;
use crate::records::dir::RunDir;

/// Where a run stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunState {
    /// Nothing to keep: start it (its demonstrations, if any, are reused).
    Fresh,
    /// It has a checkpoint and has not finished: resume it.
    Interrupted {
        /// Environment steps of its newest checkpoint.
        env_steps: u64,
    },
    /// Its last snapshot is saved and evaluated (or, without checkpoints, its `eval.csv` holds the
    /// last snapshot's round).
    Finished,
}

/// Where the run in `dir` stands, for a run of `total_env_steps`.
pub fn run_state(dir: &Path, total_env_steps: u64) -> anyhow::Result<RunState> {
    if !dir.join("config.toml").is_file() {
        return Ok(RunState::Fresh);
    }
    let Some(latest) = RunDir::open(dir)?.latest_checkpoint()? else {
        return Ok(if final_round_kept(dir, total_env_steps)? {
            RunState::Finished
        } else {
            RunState::Fresh
        });
    };
    let progress = RunProgress::load(&latest)?;
    let done = progress.env_steps >= total_env_steps
        && progress.evaluated_snapshot == Some(progress.env_steps);
    Ok(if done {
        RunState::Finished
    } else {
        RunState::Interrupted {
            env_steps: progress.env_steps,
        }
    })
}

/// Whether `dir/eval.csv` holds policy rows of a snapshot at or past `total_env_steps`: a finished
/// run kept with its results only (checkpoints removed to save space, or results restored from a
/// repository), which only a finished run can leave, since a snapshot is checkpointed before it is
/// evaluated.
fn final_round_kept(dir: &Path, total_env_steps: u64) -> anyhow::Result<bool> {
    #[derive(serde::Deserialize)]
    struct Row {
        snapshot_step: u64,
        controller: String,
    }
    let path = dir.join("eval.csv");
    if !path.is_file() {
        return Ok(false);
    }
    let mut reader =
        csv::Reader::from_path(&path).with_context(|| format!("reading {}", path.display()))?;
    // A row cut short by a crash is not a finished round: unreadable rows are passed over.
    let finished = reader
        .deserialize::<Row>()
        .flatten()
        .any(|row| row.controller == "policy" && row.snapshot_step >= total_env_steps);
    Ok(finished)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_kept_with_its_results_only_is_finished_once_its_last_round_is_in() {
        let dir_tmp = tempfile::tempdir().unwrap();
        let dir = dir_tmp.path();
        std::fs::write(dir.join("config.toml"), "").unwrap();
        let header = "snapshot_step,controller,case_index,gain_pct\n";
        std::fs::write(
            dir.join("eval.csv"),
            format!("{header}0,lut,0,5.0\n1000,policy,0,1.0\n2000,lut,0,5.0\n"),
        )
        .unwrap();
        assert_eq!(run_state(dir, 2000).unwrap(), RunState::Fresh);
        std::fs::write(
            dir.join("eval.csv"),
            format!("{header}1000,policy,0,1.0\n2031,policy,0,2.0\n2031,poli"),
        )
        .unwrap();
        assert_eq!(run_state(dir, 2000).unwrap(), RunState::Finished);
    }
}
