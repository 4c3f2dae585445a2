//! `eval.csv`: one row per evaluation episode. The row struct is the format: its fields are the
//! columns, in order, and the learning-curve figure reads the file back through it.

use common::csv_rows::Decimals;
use serde::{Deserialize, Serialize};

/// One evaluation episode of one controller on one case of the evaluation grid.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    /// Learner step of the snapshot the round belongs to.
    pub snapshot_step: u64,
    /// Controller name (`policy`, `lut`, `greedy`, …).
    pub controller: String,
    /// Policy version under evaluation (controller `policy`).
    pub policy_version: u64,
    /// Case index in the evaluation grid.
    pub case_index: u32,
    /// Mean wind speed of the case, m/s.
    #[serde(serialize_with = "Decimals::<3>::serialize")]
    pub ws_ms: f64,
    /// Mean wind direction of the case, degrees.
    #[serde(serialize_with = "Decimals::<3>::serialize")]
    pub wd_deg: f64,
    /// The turbulence box of the episode.
    pub box_id: String,
    /// Agent steps of the episode.
    pub steps: u32,
    /// Mean farm power gain versus the baseline farm, %.
    #[serde(serialize_with = "Decimals::<4>::serialize")]
    pub gain_pct: f64,
    /// Mean power of the controlled farm, W.
    #[serde(serialize_with = "Decimals::<1>::serialize")]
    pub mean_farm_power_w: f64,
    /// Mean power of the baseline farm, W.
    #[serde(serialize_with = "Decimals::<1>::serialize")]
    pub mean_baseline_power_w: f64,
    /// Yaw travel of the controlled farm: degrees turned per hour per turbine, from the zero yaw
    /// evaluation episodes start at (`orchestrator::evaluation::yaw_travel_deg_per_h`). Empty
    /// in rows an older build wrote, and for simulators that send no per-step yaws.
    #[serde(serialize_with = "Decimals::<2>::serialize_option", default)]
    pub yaw_travel_deg_per_h: Option<f64>,
}
