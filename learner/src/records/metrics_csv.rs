//! `metrics.csv`: one row every `metrics_interval_updates` gradient updates of online SAC. Column
//! names follow CleanRL's `losses/…`, `charts/…` with `_` for `/`.

use common::csv_rows::Decimals;
use serde::{Deserialize, Serialize};

/// The state of training when the row was written.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    /// Gradient updates done.
    pub updates: u64,
    /// Environment steps committed to the replay buffer.
    pub env_steps: u64,
    /// Critic loss of the last update.
    #[serde(serialize_with = "Decimals::<6>::serialize")]
    pub losses_critic: f64,
    /// Policy loss of the last update.
    #[serde(serialize_with = "Decimals::<6>::serialize")]
    pub losses_policy: f64,
    /// Entropy coefficient α.
    #[serde(serialize_with = "Decimals::<6>::serialize")]
    pub charts_alpha: f64,
    /// Mean Q value of the last batch.
    #[serde(serialize_with = "Decimals::<6>::serialize")]
    pub charts_q_mean: f64,
    /// Mean reward of the recent training episodes (`NaN` before the first).
    #[serde(serialize_with = "Decimals::<6>::serialize")]
    pub charts_mean_episode_reward: f64,
    /// Mean policy staleness of the committed batches, versions.
    #[serde(serialize_with = "Decimals::<3>::serialize")]
    pub charts_mean_staleness: f64,
    /// Gradient updates per second since the previous row.
    #[serde(serialize_with = "Decimals::<1>::serialize")]
    pub updates_per_s: f64,
    /// Environment steps per second since the previous row.
    #[serde(serialize_with = "Decimals::<1>::serialize")]
    pub env_steps_per_s: f64,
}
