//! `summary.csv`: the mean gain over the evaluation grid of every run × snapshot × controller,
//! plus, per group (arm × level) and snapshot, the mean and the standard deviation over seeds.
//!
//! Columns `arm, demo_episodes, seed, snapshot_step, controller, mean_gain_pct` (`arm` is empty in
//! a study without arms; `snapshot_step` is the nominal step, see [`super::data`]). Rows with
//! `seed = all` aggregate the seeds: controller `policy` holds their mean, `policy_std` their
//! sample standard deviation; `policy_mean` (and `policy_mean_std`) the same for the policy's
//! mean action where the runs evaluated it. The reference controllers (evaluated once per study, in the
//! inflow every run shares) have `arm`, `demo_episodes` and `seed` = `all`.

use std::path::Path;

use anyhow::Context;
use common::controller::MEAN_ACTION_POLICY;
use serde::Serialize;

use super::data::{Group, StudyData};
use super::stats::mean_std;

/// One row of `summary.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SummaryRow {
    /// The arm (empty without arms), or `all`.
    pub arm: String,
    /// Demonstration episodes, or `all`.
    pub demo_episodes: String,
    /// Run seed, or `all`.
    pub seed: String,
    /// Environment steps of the snapshot.
    pub snapshot_step: u64,
    /// `policy`, `policy_std` or a reference controller.
    pub controller: String,
    /// Mean % gain over the zero-yaw farm on the evaluation grid (or its std over seeds).
    pub mean_gain_pct: f64,
}

/// Per group and snapshot: the mean gain of each seed's policy, and their mean and std.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupCell {
    /// Arm and level.
    pub group: Group,
    /// Snapshot step.
    pub step: u64,
    /// `(seed, mean gain)` of each run that evaluated this snapshot.
    pub per_seed: Vec<(u64, f64)>,
    /// Mean over seeds.
    pub mean: f64,
    /// Standard deviation over seeds (0 with one seed).
    pub std: f64,
}

/// The group × snapshot table of the study's policies.
pub fn group_cells(data: &StudyData) -> Vec<GroupCell> {
    cells_of(data, |run, step| {
        let gains: Vec<f64> = run.policy_rows(step).map(|r| r.gain_pct).collect();
        mean_std(&gains).map(|(m, _)| m)
    })
}

/// The group × snapshot table of the policy's mean-action gains (empty unless the runs
/// evaluated them, `schedule.mean_action_evaluation`).
pub fn mean_action_cells(data: &StudyData) -> Vec<GroupCell> {
    cells_of(data, |run, step| {
        let gains: Vec<f64> = run.mean_action_rows(step).map(|r| r.gain_pct).collect();
        mean_std(&gains).map(|(m, _)| m)
    })
}

/// The group × snapshot table of the training energy: the mean training reward over every
/// online step up to each snapshot, % ([`crate::report::data::RunData::training_energy_pct`]).
pub fn energy_cells(data: &StudyData) -> Vec<GroupCell> {
    cells_of(data, |run, step| run.training_energy_pct(step))
}

/// The group × snapshot tables of the critics as each snapshot's policy met them: the TD loss
/// and the mean Q of the last `metrics.csv` row up to the snapshot. A critic that drifts marks a
/// failed arm even while its gains look fine.
pub fn critic_cells(data: &StudyData) -> (Vec<GroupCell>, Vec<GroupCell>) {
    let td = cells_of(data, |run, step| {
        run.metrics_at(step).map(|m| m.losses_critic)
    });
    let q = cells_of(data, |run, step| {
        run.metrics_at(step).map(|m| m.charts_q_mean)
    });
    (td, q)
}

/// A group × snapshot table of `value` per run, with the mean and std over seeds.
fn cells_of(
    data: &StudyData,
    value: impl Fn(&crate::report::data::RunData, u64) -> Option<f64>,
) -> Vec<GroupCell> {
    let mut cells = Vec::new();
    for group in data.groups() {
        for step in data.snapshots() {
            let per_seed: Vec<(u64, f64)> = data
                .runs_of(&group)
                .filter_map(|run| value(run, step).map(|v| (run.seed(), v)))
                .collect();
            let values: Vec<f64> = per_seed.iter().map(|p| p.1).collect();
            if let Some((mean, std)) = mean_std(&values) {
                cells.push(GroupCell {
                    group: group.clone(),
                    step,
                    per_seed,
                    mean,
                    std,
                });
            }
        }
    }
    cells
}

/// Every row of `summary.csv`, in group, snapshot, seed order; the references last. Besides the
/// policy's gain (`policy`, `policy_std`), the training energy up to each snapshot
/// (`training_energy`, `training_energy_std`: the mean training reward over the online steps so
/// far, % over the baseline farm) where the runs wrote `training.csv`.
pub fn summary_rows(data: &StudyData) -> Vec<SummaryRow> {
    let mut rows = Vec::new();
    let tables = [
        ("policy", group_cells(data)),
        (MEAN_ACTION_POLICY, mean_action_cells(data)),
        ("training_energy", energy_cells(data)),
    ];
    for (what, cells) in tables {
        rows.extend(cell_rows(what, &cells));
    }
    rows.extend(reference_rows(data));
    rows
}

/// The rows of `cells` as `summary.csv` rows of controller `what` (per seed, `all`, `all` std).
fn cell_rows(what: &str, cells: &[GroupCell]) -> Vec<SummaryRow> {
    let mut rows = Vec::new();
    for cell in cells {
        let row = |seed: String, controller: &str, value: f64| SummaryRow {
            arm: cell.group.arm.clone(),
            demo_episodes: cell.group.level.to_string(),
            seed,
            snapshot_step: cell.step,
            controller: controller.into(),
            mean_gain_pct: value,
        };
        for (seed, gain) in &cell.per_seed {
            rows.push(row(seed.to_string(), what, *gain));
        }
        rows.push(row("all".into(), what, cell.mean));
        rows.push(row("all".into(), &format!("{what}_std"), cell.std));
    }
    rows
}

/// The reference controllers' rows of `summary.csv`.
fn reference_rows(data: &StudyData) -> Vec<SummaryRow> {
    let mut rows = Vec::new();
    for (name, _, reference_rows) in data.references() {
        let steps: std::collections::BTreeSet<u64> =
            reference_rows.iter().map(|r| r.nominal_step).collect();
        for step in steps {
            let gains: Vec<f64> = reference_rows
                .iter()
                .filter(|r| r.nominal_step == step)
                .map(|r| r.gain_pct)
                .collect();
            if let Some((mean, _)) = mean_std(&gains) {
                rows.push(SummaryRow {
                    arm: "all".into(),
                    demo_episodes: "all".into(),
                    seed: "all".into(),
                    snapshot_step: step,
                    controller: name.clone(),
                    mean_gain_pct: mean,
                });
            }
        }
    }
    rows
}

/// Writes `rows` as `path`.
pub fn write_summary(path: &Path, rows: &[SummaryRow]) -> anyhow::Result<()> {
    let mut writer =
        csv::Writer::from_path(path).with_context(|| format!("writing {}", path.display()))?;
    for row in rows {
        let rounded = SummaryRow {
            mean_gain_pct: (row.mean_gain_pct * 1e4).round() / 1e4,
            ..row.clone()
        };
        writer.serialize(rounded)?;
    }
    writer.flush()?;
    Ok(())
}
