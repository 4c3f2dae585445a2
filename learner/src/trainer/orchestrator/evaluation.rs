//! Evaluation rounds: the grid's cases as tasks, and their results as rows of `eval.csv`.
//!
//! A case's gain is the paper's metric for one episode: the mean over its agent steps of
//! `100 (P_farm / P_baseline − 1)`, with the baseline farm simulated in the identical inflow; steps
//! where the baseline produces nothing are left out. The round's figure is the mean over its cases.

use std::collections::BTreeMap;

use common::proto::EpisodeReport;

use crate::run::dir::CsvLog;
use crate::run::eval_csv::EvalRow;
use crate::service::task_board::{WorkItem, WorkKind};

/// Mean % gain over the steps of one evaluation episode.
pub fn episode_gain_pct(report: &EpisodeReport) -> f64 {
    let (sum, n) = report
        .farm_power_w
        .iter()
        .zip(&report.baseline_power_w)
        .filter(|(_, base)| **base > 0.0)
        .fold((0.0, 0usize), |(s, n), (agent, base)| {
            (s + 100.0 * (agent / base - 1.0), n + 1)
        });
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// The work items of one round: every case for every controller.
pub fn round_items(
    controllers: &[(String, u64)],
    cases: u32,
    snapshot_step: u64,
    run_seed: u64,
) -> Vec<WorkItem> {
    let mut items = Vec::new();
    for (controller, policy_version) in controllers {
        for case_index in 0..cases {
            items.push(WorkItem {
                kind: WorkKind::Evaluate {
                    controller: controller.clone(),
                    case_index,
                    policy_version: *policy_version,
                    snapshot_step,
                },
                episode_seed: crate::trainer::seeds::evaluation_episode_seed(
                    run_seed,
                    case_index.into(),
                ),
            });
        }
    }
    items
}

/// Collects one round's results and writes them to `eval.csv`.
pub struct EvalRound {
    expected: usize,
    gains: BTreeMap<String, Vec<f64>>,
    received: usize,
}

impl EvalRound {
    /// A round waiting for `expected` episodes.
    pub fn new(expected: usize) -> Self {
        Self {
            expected,
            gains: BTreeMap::new(),
            received: 0,
        }
    }

    /// Whether every episode has come back.
    pub fn is_complete(&self) -> bool {
        self.received >= self.expected
    }

    /// Records one evaluation episode.
    pub fn record(
        &mut self,
        item: &WorkItem,
        report: &EpisodeReport,
        log: &mut CsvLog<EvalRow>,
    ) -> anyhow::Result<()> {
        let WorkKind::Evaluate {
            controller,
            case_index,
            policy_version,
            snapshot_step,
        } = &item.kind
        else {
            anyhow::bail!("not an evaluation episode: {item:?}");
        };
        let gain = episode_gain_pct(report);
        log.row(&EvalRow {
            snapshot_step: *snapshot_step,
            controller: controller.clone(),
            policy_version: *policy_version,
            case_index: *case_index,
            ws_ms: report.ws_ms,
            wd_deg: report.wd_deg,
            box_id: report.box_id.clone(),
            steps: report.steps,
            gain_pct: gain,
            mean_farm_power_w: report.mean_farm_power_w,
            mean_baseline_power_w: report.mean_baseline_power_w,
        })?;
        self.gains.entry(controller.clone()).or_default().push(gain);
        self.received += 1;
        Ok(())
    }

    /// Mean gain per controller.
    pub fn mean_gains(&self) -> BTreeMap<String, f64> {
        self.gains
            .iter()
            .map(|(c, g)| (c.clone(), g.iter().sum::<f64>() / g.len().max(1) as f64))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_is_the_mean_of_per_step_ratios_skipping_dead_baseline_steps() {
        let report = EpisodeReport {
            farm_power_w: vec![110.0, 90.0, 5.0],
            baseline_power_w: vec![100.0, 100.0, 0.0],
            ..Default::default()
        };
        assert!((episode_gain_pct(&report) - 0.0).abs() < 1e-12);
        let better = EpisodeReport {
            farm_power_w: vec![106.0, 104.0],
            baseline_power_w: vec![100.0, 100.0],
            ..Default::default()
        };
        assert!((episode_gain_pct(&better) - 5.0).abs() < 1e-9);
    }

    #[test]
    fn a_round_covers_every_case_for_every_controller_with_shared_seeds() {
        let items = round_items(&[("policy".into(), 3), ("lut".into(), 0)], 4, 1000, 9);
        assert_eq!(items.len(), 8);
        assert_eq!(
            items[0].episode_seed, items[4].episode_seed,
            "same case, same inflow"
        );
        assert_ne!(items[0].episode_seed, items[1].episode_seed);
    }
}
