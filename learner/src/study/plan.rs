//! A study's runs: one ordinary run per (level, seed) under `runs/<name>/<level>-s<seed>/`, with
//! its own run config, and where each stands on disk.
//!
//! Every run gets the study's config with its own `name`, `seed` and `schedule.demo_episodes`.
//! The reference controllers (Greedy, LUT) face the same inflow in every run (the evaluation
//! seeds derive from `env.boxes.seed`), so only the first run evaluates them; the report takes
//! them from there for the whole study.

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::run::config::RunConfig;
use crate::run::dir::RunDir;
use crate::trainer::orchestrator::progress::RunProgress;

/// One run of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedRun {
    /// Folder name, `<level>-s<seed>`.
    pub name: String,
    /// Demonstration episodes.
    pub demo_episodes: u64,
    /// Run seed.
    pub seed: u64,
    /// Its run config.
    pub config: RunConfig,
}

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
    /// Its last snapshot is saved and evaluated.
    Finished,
}

/// The folder name of a run: `<level>-s<seed>`.
pub fn run_name(demo_episodes: u64, seed: u64) -> String {
    format!("{demo_episodes}-s{seed}")
}

/// The study's runs, seed-major, in the order of the config's levels and seeds.
pub fn plan(study_config: &RunConfig) -> Vec<PlannedRun> {
    let study = study_config.study.clone().unwrap_or_default();
    let mut runs = Vec::new();
    for &seed in &study.seeds {
        for &level in &study.demo_episodes {
            let mut config = study_config.clone();
            config.name = run_name(level, seed);
            config.seed = seed;
            config.schedule.demo_episodes = level;
            config.study = None;
            if !runs.is_empty() {
                config.schedule.reference_controllers.clear();
            }
            runs.push(PlannedRun {
                name: config.name.clone(),
                demo_episodes: level,
                seed,
                config,
            });
        }
    }
    runs
}

/// The study's folder: `<runs_dir>/<name>`.
pub fn study_dir(runs_dir: &Path, study_config: &RunConfig) -> PathBuf {
    runs_dir.join(&study_config.name)
}

/// Where the run in `dir` stands, for a run of `total_env_steps`.
pub fn run_state(dir: &Path, total_env_steps: u64) -> anyhow::Result<RunState> {
    if !dir.join("config.toml").is_file() {
        return Ok(RunState::Fresh);
    }
    let Some(latest) = RunDir::open(dir)?.latest_checkpoint()? else {
        return Ok(RunState::Fresh);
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

/// Prepares a fresh start of a run: removes what an attempt without a checkpoint left (its logs
/// and partial evaluation files; the demonstrations stay, to be reused) and writes its config.
pub fn prepare_fresh(dir: &Path, run: &PlannedRun) -> anyhow::Result<()> {
    for file in [
        "eval.csv",
        "metrics.csv",
        "pretrain_policy.csv",
        "pretrain_critic.csv",
        "learning_curve.png",
    ] {
        let path = dir.join(file);
        if path.exists() {
            std::fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?;
        }
    }
    let evaluation = dir.join("evaluation");
    if evaluation.exists() {
        std::fs::remove_dir_all(&evaluation)
            .with_context(|| format!("removing {}", evaluation.display()))?;
    }
    let run_dir = RunDir::create(dir)?;
    std::fs::write(run_dir.config(), run.config.to_toml_string())
        .with_context(|| format!("writing {}", run_dir.config().display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::config::StudyConfig;
    use common::env_config::EnvConfig;

    #[test]
    fn every_level_and_seed_is_a_run_and_only_the_first_evaluates_references() {
        let mut config = RunConfig::quick();
        config.study = Some(StudyConfig {
            demo_episodes: vec![0, 10],
            seeds: vec![1, 2],
            ..StudyConfig::default()
        });
        let runs = plan(&config);
        let names: Vec<&str> = runs.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["0-s1", "10-s1", "0-s2", "10-s2"]);
        assert_eq!(runs[3].config.seed, 2);
        assert_eq!(runs[3].config.schedule.demo_episodes, 10);
        assert_eq!(
            runs[0].config.schedule.reference_controllers,
            [common::controller::ControllerKind::Lut]
        );
        assert!(runs[1..]
            .iter()
            .all(|r| r.config.schedule.reference_controllers.is_empty()));
        assert!(runs.iter().all(|r| r.config.study.is_none()));
        assert_eq!(
            runs[0].config.env.boxes.seed, runs[3].config.env.boxes.seed,
            "one box library for the whole study"
        );
    }

    #[test]
    fn the_shipped_study_configs_are_the_papers_and_the_small_one() {
        let paper = RunConfig::from_toml_str(
            include_str!("../../../configs/paper-study.toml"),
            "configs/paper-study.toml",
        )
        .unwrap();
        let runs = plan(&paper);
        assert_eq!(runs.len(), 20, "4 levels x 5 seeds");
        let s = &runs[0].config.schedule;
        assert_eq!(
            (s.total_env_steps, s.snapshot_interval_steps),
            (1_000_000, 250_000)
        );
        assert!(s.stochastic_evaluation);
        assert_eq!(
            runs[0].config.env,
            EnvConfig::default(),
            "the paper's environment and grid"
        );
        assert_eq!(runs[0].config.replay.capacity, 1_000_000);
        let small = RunConfig::from_toml_str(
            include_str!("../../../configs/study-small.toml"),
            "configs/study-small.toml",
        )
        .unwrap();
        let runs = plan(&small);
        assert_eq!(runs.len(), 8, "4 levels x 2 seeds");
        assert_eq!(
            runs[0].config.env,
            EnvConfig::default(),
            "the full 168-case grid"
        );
        assert_eq!(runs[7].config.schedule.total_env_steps, 20_000);
    }

    #[test]
    fn a_run_without_checkpoint_is_fresh_and_keeps_its_demonstrations() {
        let dir_tmp = tempfile::tempdir().unwrap();
        let dir = dir_tmp.path().to_path_buf();
        let run = &plan(&RunConfig::quick())[0];
        assert_eq!(run_state(&dir, 10).unwrap(), RunState::Fresh);
        std::fs::create_dir_all(dir.join("demos")).unwrap();
        std::fs::write(dir.join("demos").join("demos.bin"), b"kept").unwrap();
        std::fs::write(dir.join("eval.csv"), b"partial").unwrap();
        prepare_fresh(&dir, run).unwrap();
        assert!(!dir.join("eval.csv").exists());
        assert!(dir.join("demos").join("demos.bin").exists());
        assert_eq!(run_state(&dir, 10).unwrap(), RunState::Fresh);
        let latest = dir.join("checkpoints").join("step_10");
        std::fs::create_dir_all(&latest).unwrap();
        RunDir::open(&dir).unwrap().mark_latest(&latest).unwrap();
        let mut progress = RunProgress {
            env_steps: 10,
            ..RunProgress::default()
        };
        progress.save(&latest).unwrap();
        assert_eq!(
            run_state(&dir, 10).unwrap(),
            RunState::Interrupted { env_steps: 10 }
        );
        progress.evaluated_snapshot = Some(10);
        progress.save(&latest).unwrap();
        assert_eq!(run_state(&dir, 10).unwrap(), RunState::Finished);
    }
}
