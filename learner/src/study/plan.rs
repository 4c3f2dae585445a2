//! A study's runs: one ordinary run per (level, seed) under `runs/<name>/<level>-s<seed>/` (per
//! (arm, level, seed) under `<arm>-<level>-s<seed>/` when the study has arms), with its own run
//! config, and where each stands on disk.
//!
//! Every run gets the study's config (with its arm's settings laid over it) with its own `name`,
//! `seed`, `arm` and `schedule.demo_episodes`.
//! The reference controllers (Greedy, LUT) face the same inflow in every run (the evaluation
//! seeds derive from `env.boxes.seed`), so only the first run evaluates them; the report takes
//! them from there for the whole study.

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::records::config::RunConfig;
use crate::records::dir::RunDir;
use crate::study::config::ArmConfig;
use crate::study::file::StudyFile;

/// One run of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedRun {
    /// Folder name, `<level>-s<seed>` or `<arm>-<level>-s<seed>`.
    pub name: String,
    /// Its arm (empty in a study without arms).
    pub arm: String,
    /// Demonstration episodes.
    pub demo_episodes: u64,
    /// Run seed.
    pub seed: u64,
    /// Its run config.
    pub config: RunConfig,
    /// The run it branches from and the step (an arm's `branch`); `None`: from the beginning.
    pub branch: Option<PlannedBranch>,
}

/// A run's branch point in its study.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlannedBranch {
    /// The parent run's folder name.
    pub parent: String,
    /// The parent's first snapshot at or after this many online steps.
    pub step: u64,
}

/// The folder name of a run: `<level>-s<seed>`, or `<arm>-<level>-s<seed>` in an arm.
pub fn run_name(arm: &str, demo_episodes: u64, seed: u64) -> String {
    if arm.is_empty() {
        format!("{demo_episodes}-s{seed}")
    } else {
        format!("{arm}-{demo_episodes}-s{seed}")
    }
}

/// Lays `set` over `base`: tables merge key by key, anything else is replaced.
fn lay_over(base: &mut toml::Table, set: &toml::Table) {
    for (key, value) in set {
        match (base.get_mut(key), value) {
            (Some(toml::Value::Table(below)), toml::Value::Table(above)) => lay_over(below, above),
            _ => {
                base.insert(key.clone(), value.clone());
            }
        }
    }
}

/// The study's config (without its `[study]` table) with `arm`'s settings laid over it.
fn arm_config(base: &RunConfig, arm: &ArmConfig, index: usize) -> anyhow::Result<RunConfig> {
    let mut table = toml::Table::try_from(base).context("the study config as TOML")?;
    lay_over(&mut table, &arm.set);
    let text = toml::to_string(&table).context("the arm's config as TOML")?;
    RunConfig::from_toml_str(&text, &format!("study.arms[{index}] ({})", arm.name))
}

/// The study's runs, seed-major, then in the order of the arms and their levels. A setting of an
/// arm that does not fit the run config is an error that names the arm.
pub fn plan(file: &StudyFile) -> anyhow::Result<Vec<PlannedRun>> {
    let study = &file.study;
    let base = file.base.clone();
    let implicit = [ArmConfig {
        name: String::new(),
        demo_episodes: Vec::new(),
        set: toml::Table::new(),
        branch: None,
    }];
    let arms = if study.arms.is_empty() {
        &implicit[..]
    } else {
        &study.arms[..]
    };
    let arm_configs = arms
        .iter()
        .enumerate()
        .map(|(index, arm)| arm_config(&base, arm, index))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut runs: Vec<PlannedRun> = Vec::new();
    for &seed in &study.seeds {
        for (arm, arm_base) in arms.iter().zip(&arm_configs) {
            for &level in arm.levels(&study.demo_episodes) {
                let mut config = arm_base.clone();
                config.name = run_name(&arm.name, level, seed);
                config.seed = seed;
                config.arm.clone_from(&arm.name);
                config.schedule.demo_episodes = level;
                if !runs.is_empty() {
                    config.schedule.reference_controllers.clear();
                }
                let branch = arm.branch.as_ref().map(|b| PlannedBranch {
                    parent: run_name(&b.from, level, seed),
                    step: b.step,
                });
                if let Some(branch) = &branch {
                    let parent =
                        runs.iter()
                            .find(|r| r.name == branch.parent)
                            .with_context(|| {
                                format!(
                                    "{} branches from {}, which the study does not plan",
                                    config.name, branch.parent
                                )
                            })?;
                    crate::study::branches::check_branch(&parent.config, &config)?;
                }
                runs.push(PlannedRun {
                    name: config.name.clone(),
                    arm: arm.name.clone(),
                    demo_episodes: level,
                    seed,
                    config,
                    branch,
                });
            }
        }
    }
    Ok(runs)
}

/// The study's folder: `<runs_dir>/<name>`.
pub fn study_dir(runs_dir: &Path, file: &StudyFile) -> PathBuf {
    runs_dir.join(&file.base.name)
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

/// The plan of `configs/<file>`, a study config the repository ships (for tests).
#[cfg(test)]
pub(crate) fn shipped_plan(file: &str) -> Vec<PlannedRun> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../configs")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    plan(&StudyFile::from_toml_str(&text, &format!("configs/{file}")).unwrap()).unwrap()
}

#[cfg(test)]
mod tests;
