//! `pretrain_policy.csv` and `pretrain_critic.csv`: the behaviour-cloning loss curves, one row per
//! epoch.

use common::csv_rows::Decimals;
use serde::{Deserialize, Serialize};

/// The losses after one epoch of pretraining.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PretrainRow {
    /// The epoch, from 1.
    pub epoch: usize,
    /// Mean loss on the training split.
    #[serde(serialize_with = "Decimals::<6>::serialize")]
    pub train_loss: f64,
    /// Mean loss on the validation split.
    #[serde(serialize_with = "Decimals::<6>::serialize")]
    pub validation_loss: f64,
}
