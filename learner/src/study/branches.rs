//! Study arms that branch from an earlier arm's runs (`[[study.arms]] branch`,
//! [`crate::study::config::ArmBranch`]): the check that a branching run keeps what a branch cannot
//! change, and the parent's checkpoint it starts from. The runner starts such a run once that
//! checkpoint exists, as `learner train --branch-from` would (`crate::run::branch`).

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::run::config::RunConfig;
use crate::study::plan::{PlannedBranch, PlannedRun};
use crate::trainer::orchestrator::progress::RunProgress;

/// Checks that `config` keeps what a branch from the planned run `branch.parent` cannot change.
pub fn check_branch(
    runs: &[PlannedRun],
    branch: &PlannedBranch,
    config: &RunConfig,
) -> anyhow::Result<()> {
    let parent = runs
        .iter()
        .find(|r| r.name == branch.parent)
        .with_context(|| {
            format!(
                "run {} branches from {}, which the study does not plan",
                config.name, branch.parent
            )
        })?;
    let parent_table = toml::Table::try_from(&parent.config)?;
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
    use crate::study::plan::plan;

    #[test]
    fn a_branching_arm_names_its_parent_run_and_may_not_change_what_a_branch_keeps() {
        let study = |probe_set: &str, from: &str| {
            format!(
                "name = \"b\"\n[study]\ndemo_episodes = [10]\nseeds = [1, 2]\n\
                 [[study.arms]]\nname = \"base\"\n[[study.arms]]\nname = \"probe\"\n\
                 branch = {{ from = \"{from}\", step = 2000 }}\nset = {{ {probe_set} }}\n"
            )
        };
        let text = study("finetune = { demo_share = 0.5 }", "base");
        let runs = plan(&RunConfig::from_toml_str(&text, "t").unwrap()).unwrap();
        let probe = runs.iter().find(|r| r.name == "probe-10-s2").unwrap();
        let want = PlannedBranch {
            parent: "base-10-s2".into(),
            step: 2000,
        };
        assert_eq!(probe.branch, Some(want));
        assert!(runs
            .iter()
            .filter(|r| r.arm == "base")
            .all(|r| r.branch.is_none()));
        let text = study("sac = { batch_size = 64 }", "base");
        let error = plan(&RunConfig::from_toml_str(&text, "t").unwrap()).unwrap_err();
        assert!(
            format!("{error:#}").contains("`sac.batch_size`"),
            "{error:#}"
        );
        let error = RunConfig::from_toml_str(&study("", "later"), "t").unwrap_err();
        assert!(
            format!("{error:#}").contains("study.arms[1].branch.from"),
            "{error:#}"
        );
    }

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
