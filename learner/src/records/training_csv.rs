//! `training.csv`: one row per online training episode as it enters the replay buffer, with the
//! power gained or lost against the baseline farm while training (the reward is the farm's
//! relative power gain, `P / P_baseline − 1`, per step). Its last column, the mean reward over
//! every online step so far, is the farm operator's view of training: the energy a run has cost
//! or earned before it is done.

use common::csv_rows::Decimals;
use serde::{Deserialize, Serialize};

/// One training episode taken into the replay buffer.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingRow {
    /// Online environment steps in the buffer after this episode.
    pub env_steps: u64,
    /// Steps of the episode.
    pub episode_steps: u64,
    /// Mean per-step reward of the episode (relative power gain, 0.01 = 1 %).
    #[serde(serialize_with = "Decimals::<6>::serialize")]
    pub mean_reward: f64,
    /// Mean per-step reward over every online step so far.
    #[serde(serialize_with = "Decimals::<6>::serialize")]
    pub cumulative_mean_reward: f64,
}
