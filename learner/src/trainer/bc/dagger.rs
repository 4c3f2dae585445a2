//! DAgger after the first cloning (Ross, Gordon and Bagnell 2011; docs/training.md, "DAgger"):
//! `[pretrain.dagger]`. The cloned policy runs on training conditions while the expert labels the
//! states it visits; the labelled states join the demonstrations and the policy is cloned again,
//! `rounds` times. Round `k` (from 1) mixes in the expert with probability `β_k = beta^k` per step
//! (Ross et al.'s `β_i = p^(i−1)` with the demonstrations as their first, pure-expert iteration).
//!
//! The labels train the policy only. The critics keep the demonstrations' Monte-Carlo returns:
//! a labelling rollout's rewards follow the actions the farm took, not the expert's, and the
//! expert's continuation from a visited state would need a simulation of its own from that state
//! (the wake field and the turbulence box position included) for every labelled step.

use serde::{Deserialize, Serialize};

/// `[pretrain.dagger]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DaggerConfig {
    /// Labelling rounds after the first cloning (`0`: no DAgger, the paper's pretraining).
    pub rounds: u64,
    /// Labelling episodes per round.
    pub episodes_per_round: u64,
    /// `p` of the mixture: round `k` takes the expert's action with probability `p^k`.
    pub beta: f64,
}

impl Default for DaggerConfig {
    fn default() -> Self {
        Self {
            rounds: 0,
            episodes_per_round: 10,
            beta: 0.5,
        }
    }
}

impl DaggerConfig {
    /// `β_k`, the expert share of round `round` (from 1).
    pub fn expert_share(&self, round: u64) -> f64 {
        self.beta.powi(i32::try_from(round).unwrap_or(i32::MAX))
    }

    /// Why the settings cannot run, naming the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if !(0.0..=1.0).contains(&self.beta) {
            return Err((
                "pretrain.dagger.beta".into(),
                format!("must lie in [0, 1], not {}", self.beta),
            ));
        }
        if self.rounds > 0 && self.episodes_per_round == 0 {
            return Err((
                "pretrain.dagger.episodes_per_round".into(),
                "must be at least 1 when there are rounds".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_expert_share_halves_each_round_and_bad_settings_name_their_field() {
        let config = DaggerConfig {
            rounds: 3,
            ..DaggerConfig::default()
        };
        let shares: Vec<f64> = (1..=3).map(|k| config.expert_share(k)).collect();
        assert_eq!(shares, [0.5, 0.25, 0.125]);
        let bad = DaggerConfig {
            beta: 1.5,
            ..config.clone()
        };
        assert_eq!(bad.validate().unwrap_err().0, "pretrain.dagger.beta");
        let empty = DaggerConfig {
            episodes_per_round: 0,
            ..config
        };
        assert_eq!(
            empty.validate().unwrap_err().0,
            "pretrain.dagger.episodes_per_round"
        );
    }
}
