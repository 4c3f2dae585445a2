//! Study arms that branch from an earlier arm's runs (`[[study.arms]] branch`,
//! [`crate::study::config::ArmBranch`]): the check that a branching run keeps what a branch cannot
//! change, and the parent's checkpoint it starts from. The runner starts such a run once that
//! checkpoint exists, as `learner train --branch-from` would (`crate::run::branch`).

use std::path::{Path, PathBuf};

use crate::orchestrator::progress::RunProgress;
use crate::records::config::RunConfig;

/// Checks that `config`, a run that branches from the run of `parent`, keeps what a branch cannot
/// change; the error names the arms and the key.
pub fn check_branch(parent: &RunConfig, config: &RunConfig) -> anyhow::Result<()> {
    let parent_table = toml::Table::try_from(parent)?;
    let table = toml::Table::try_from(config)?;
    if let Some((key, why)) = crate::run::branch::changed_fixed_key(&parent_table, &table) {
        anyhow::bail!(
            "study arm `{}` branches from `{}` but sets `{key}`, which a branch cannot change ({why})",
            config.arm,
            parent.arm
        );
    }
    Ok(())
}

/// The checkpoint a run branching from `parent_dir` at `step` starts from: the parent's first
/// checkpoint at or after `step` whose evaluation round is done (or a stop checkpoint); `None`
/// while it has none.
pub fn branch_checkpoint(parent_dir: &Path, step: u64) -> Option<PathBuf> {
    let entries = std::fs::read_dir(parent_dir.join("checkpoints")).ok()?;
    entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter_map(|dir| {
            let progress = RunProgress::load(&dir).ok()?;
            let settled =
                progress.interrupted || progress.evaluated_snapshot == Some(progress.env_steps);
            (settled && progress.env_steps >= step).then_some((progress.env_steps, dir))
        })
        .min()
        .map(|(_, dir)| dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_branch_point_is_the_first_settled_checkpoint_at_or_after_the_step() {
        let dir = tempfile::tempdir().unwrap();
        let save = |name: &str, env_steps: u64, evaluated: bool| {
            let folder = dir.path().join("checkpoints").join(name);
            std::fs::create_dir_all(&folder).unwrap();
            let progress = RunProgress {
                env_steps,
                evaluated_snapshot: evaluated.then_some(env_steps),
                ..RunProgress::default()
            };
            progress.save(&folder).unwrap();
        };
        assert_eq!(branch_checkpoint(dir.path(), 100), None);
        save("step_90", 90, true);
        save("step_130", 130, false);
        assert_eq!(
            branch_checkpoint(dir.path(), 100),
            None,
            "130's round is not done"
        );
        save("step_210", 210, true);
        save("step_170", 170, true);
        let found = branch_checkpoint(dir.path(), 100).unwrap();
        assert!(found.ends_with("step_170"), "{}", found.display());
    }
}
