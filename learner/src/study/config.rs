//! The `[study]` table of a run config: which pretraining levels and seeds `learner study` runs,
//! and what the report at its end shows.
//!
//! ```toml
//! [study]
//! demo_episodes = [0, 10, 50, 200]   # the paper's None, Small, Medium, Large
//! seeds = [1, 2, 3, 4, 5]
//! [study.report]
//! case_ws_ms = 12.0                  # the single case of the time-series figures
//! case_wd_deg = 275.0
//! case_box = 0
//! flow_time_s = 3000.0               # time of the flow-field snapshot
//! boxplot_steps = [0, 250000, 500000]
//! ```
//!
//! Arms compare variants of the run config on the same levels and seeds (e.g. fine-tuning
//! options): each arm names the settings it lays over the study's config, as TOML tables, and
//! may run other levels than the study's. With arms, a run is `<arm>-<level>-s<seed>`.
//!
//! ```toml
//! [[study.arms]]
//! name = "paper"                     # nothing changed
//! [[study.arms]]
//! name = "safe"
//! set = { finetune = { preset = "safe" } }
//! [[study.arms]]
//! name = "none"
//! demo_episodes = [0]                # this arm's levels instead of the study's
//! ```
//!
//! An arm may branch from an earlier arm's runs instead of starting from scratch: its run of a
//! level and seed starts from the checkpoint of the parent arm's run of that level and seed at the
//! first snapshot at or after `step` (`learner train --branch-from`, docs/training.md
//! "Reproducible probes and branching"), so that probes share their first steps and nothing is pretrained twice.
//!
//! ```toml
//! [[study.arms]]
//! name = "bc05"
//! branch = { from = "paper", step = 20000 }
//! set = { finetune = { bc_weight = 0.5, bc_decay_updates = 20000 } }
//! ```

use serde::{Deserialize, Serialize};

/// The levels × seeds of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StudyConfig {
    /// Expert demonstration episodes of each pretraining level. Default `[0, 10, 50, 200]`.
    pub demo_episodes: Vec<u64>,
    /// Run seeds. Default `[1, 2, 3, 4, 5]`.
    pub seeds: Vec<u64>,
    /// What the report shows.
    pub report: ReportConfig,
    /// Variants of the run config, each run on its levels × the seeds. Default none: one
    /// implicit arm, the config as it is.
    pub arms: Vec<ArmConfig>,
}

impl Default for StudyConfig {
    fn default() -> Self {
        Self {
            demo_episodes: vec![0, 10, 50, 200],
            seeds: vec![1, 2, 3, 4, 5],
            report: ReportConfig::default(),
            arms: Vec::new(),
        }
    }
}

/// One arm of a study: a named variant of the study's run config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmConfig {
    /// Its name: the runs' folder prefix and the report's label (letters, digits, `_`).
    pub name: String,
    /// Its levels; empty = the study's `demo_episodes`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub demo_episodes: Vec<u64>,
    /// Settings laid over the study's config, table by table (`{ finetune = { preset = "safe" } }`
    /// changes that one field and keeps the rest of `[finetune]`). Default: none.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub set: toml::Table,
    /// Start each run from a checkpoint of an earlier arm's run of the same level and seed.
    /// Default: none (from the beginning).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub branch: Option<ArmBranch>,
}

/// Where an arm's runs branch from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmBranch {
    /// The parent arm (listed before this one).
    pub from: String,
    /// The branch point: the parent run's first snapshot at or after this many online steps.
    pub step: u64,
}

impl ArmConfig {
    /// This arm's levels, given the study's.
    pub fn levels<'a>(&'a self, study_levels: &'a [u64]) -> &'a [u64] {
        if self.demo_episodes.is_empty() {
            study_levels
        } else {
            &self.demo_episodes
        }
    }
}

/// Choices of the report's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportConfig {
    /// Wind speed of the single case of `case_timeseries.png`, `case_mean_std.png` and
    /// `flow.png`, m/s (the grid's nearest). Default 12 (the paper's first figure).
    pub case_ws_ms: f64,
    /// Wind direction of that case, degrees (the grid's nearest). Default 275.
    pub case_wd_deg: f64,
    /// Evaluation box of `case_timeseries.png` and `flow.png`. Default 0.
    pub case_box: usize,
    /// Time of the flow-field snapshot after the first action, s (clamped to the episode).
    /// Default 3000 (the paper's).
    pub flow_time_s: f64,
    /// Snapshots of `boxplots.png` (the nearest evaluated ones); empty = the first, middle and
    /// last snapshot. Default empty.
    pub boxplot_steps: Vec<u64>,
    /// Arms of a second learning-curve figure, `learning_curves_selected.png`, drawn beside the one
    /// of every group when a study has too many arms to read in one plot; empty = no second
    /// figure. Default empty.
    pub curve_arms: Vec<String>,
}

impl Default for ReportConfig {
    fn default() -> Self {
        Self {
            case_ws_ms: 12.0,
            case_wd_deg: 275.0,
            case_box: 0,
            flow_time_s: 3000.0,
            boxplot_steps: Vec::new(),
            curve_arms: Vec::new(),
        }
    }
}

impl StudyConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let fail = |f: &str, r: &str| Err((format!("study.{f}"), r.to_string()));
        if self.demo_episodes.is_empty() {
            return fail("demo_episodes", "needs at least one level");
        }
        if self.seeds.is_empty() {
            return fail("seeds", "needs at least one seed");
        }
        let unique =
            |v: &[u64]| v.iter().collect::<std::collections::HashSet<_>>().len() == v.len();
        if !unique(&self.demo_episodes) {
            return fail("demo_episodes", "levels must differ");
        }
        if !unique(&self.seeds) {
            return fail("seeds", "seeds must differ");
        }
        if !(self.report.flow_time_s.is_finite() && self.report.flow_time_s > 0.0) {
            return fail("report.flow_time_s", "must be a positive number of seconds");
        }
        let names: Vec<&str> = self.arms.iter().map(|a| a.name.as_str()).collect();
        if let Some(unknown) = self
            .report
            .curve_arms
            .iter()
            .find(|a| !names.contains(&a.as_str()))
        {
            return fail(
                "report.curve_arms",
                &format!(
                    "`{unknown}` is not one of the study's arms ({})",
                    names.join(", ")
                ),
            );
        }
        for (index, arm) in self.arms.iter().enumerate() {
            let field = format!("arms[{index}]");
            let well_formed = !arm.name.is_empty()
                && arm
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_');
            if !well_formed {
                return fail(
                    &format!("{field}.name"),
                    "needs letters, digits or `_` only (it names run folders)",
                );
            }
            if names[..index].contains(&arm.name.as_str()) {
                return fail(&format!("{field}.name"), "arm names must differ");
            }
            if !unique(&arm.demo_episodes) {
                return fail(&format!("{field}.demo_episodes"), "levels must differ");
            }
            if let Some(branch) = &arm.branch {
                let Some(parent) = self.arms[..index].iter().find(|a| a.name == branch.from) else {
                    return fail(
                        &format!("{field}.branch.from"),
                        &format!("`{}` is not an arm listed before this one", branch.from),
                    );
                };
                let parent_levels = parent.levels(&self.demo_episodes);
                if let Some(level) = arm
                    .levels(&self.demo_episodes)
                    .iter()
                    .find(|l| !parent_levels.contains(l))
                {
                    return fail(
                        &format!("{field}.branch.from"),
                        &format!("arm `{}` has no runs of level {level}", branch.from),
                    );
                }
            }
            let sets_level = arm
                .set
                .get("schedule")
                .and_then(toml::Value::as_table)
                .is_some_and(|t| t.contains_key("demo_episodes"));
            if sets_level {
                return fail(
                    &format!("{field}.set.schedule.demo_episodes"),
                    "levels are the arm's `demo_episodes`, not a setting",
                );
            }
            for key in ["name", "seed", "study", "arm"] {
                if arm.set.contains_key(key) {
                    return fail(
                        &format!("{field}.set.{key}"),
                        "is set by the study for every run, not by an arm",
                    );
                }
            }
        }
        Ok(())
    }
}
