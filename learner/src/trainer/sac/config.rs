//! SAC hyper-parameters: the paper's settings (§2.2), stable-baselines3's defaults where it is silent.

use serde::{Deserialize, Serialize};

use crate::service::rate_limiter::UpdateSchedule;

/// Every knob of the SAC learner. Unknown keys in a config file are errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SacConfig {
    /// Widths of the hidden ReLU layers of the policy network and of each critic. Paper:
    /// `[256, 256]`.
    pub hidden_sizes: Vec<usize>,
    /// Discount factor γ of the Bellman target. Paper: 0.99.
    pub gamma: f64,
    /// Polyak coefficient τ of the target critics, `φ' ← (1 − τ) φ' + τ φ`. SB3: 0.005.
    pub tau: f64,
    /// Adam learning rate of policy, critics and entropy coefficient. SB3: 3e-4.
    pub learning_rate: f64,
    /// Adam β1. PyTorch: 0.9.
    pub adam_beta1: f64,
    /// Adam β2. PyTorch: 0.999.
    pub adam_beta2: f64,
    /// Adam ε. PyTorch: 1e-8.
    pub adam_eps: f64,
    /// Transitions per gradient update. SB3: 256.
    pub batch_size: usize,
    /// Transitions inserted before the first update. SB3: 100.
    pub learning_starts: u64,
    /// Gradient updates per inserted transition once learning has started (1.0 = one update per
    /// environment step, SB3's `train_freq = 1, gradient_steps = 1`).
    pub gradient_steps_per_insert: f64,
    /// Initial entropy coefficient α (SB3's `ent_coef = "auto"` starts at 1.0).
    pub initial_alpha: f64,
    /// Target entropy of the automatic α tuning; `None` means −dim(A) (SB3's "auto").
    pub target_entropy: Option<f64>,
    /// Lower clamp of the policy's log σ. SB3: −20.
    pub log_std_min: f64,
    /// Upper clamp of the policy's log σ. SB3: 2.
    pub log_std_max: f64,
    /// Updates between Polyak steps of the target critics. SB3: 1.
    pub target_update_interval: u64,
    /// Layer normalisation in the critics: every hidden layer of each critic is Linear →
    /// LayerNorm → ReLU (not the output layer, not the policy), in pretraining and online alike.
    /// RLPD's guard against values that run away with offline data in the batch (Ball et al.
    /// 2023). Paper: false.
    pub critic_layer_norm: bool,
    /// Actions of the exported policy smaller than this in magnitude are sent as 0 by whoever
    /// runs it (actors, `windfarm_gym`): the policy holds a yaw where its action is only the
    /// clone's small bias (docs/training.md, "Where the cloned policy loses"). The updates train
    /// the network as always; the band travels in the policy file. Paper: 0 (none).
    pub action_dead_band: f64,
    /// Seed of weight initialisation and of the exploration noise in the updates. In a run this is the per-stream seed, mixed with the run
    /// seed (`RunConfig::with_agent_seeds`); default 0.
    pub seed: u64,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            hidden_sizes: vec![256, 256],
            gamma: 0.99,
            tau: 0.005,
            learning_rate: 3e-4,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            batch_size: 256,
            learning_starts: 100,
            gradient_steps_per_insert: 1.0,
            initial_alpha: 1.0,
            target_entropy: None,
            log_std_min: -20.0,
            action_dead_band: 0.0,
            log_std_max: 2.0,
            target_update_interval: 1,
            critic_layer_norm: false,
            seed: 0,
        }
    }
}

impl SacConfig {
    /// The target entropy for an action space of `act_dim` dimensions.
    pub fn target_entropy_for(&self, act_dim: usize) -> f64 {
        self.target_entropy.unwrap_or(-(act_dim as f64))
    }

    /// The update schedule the rate limiter follows: `learning_starts` and
    /// `gradient_steps_per_insert`.
    pub fn update_schedule(&self) -> UpdateSchedule {
        UpdateSchedule {
            learning_starts: self.learning_starts,
            gradient_steps_per_insert: self.gradient_steps_per_insert,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_and_unknown_keys_fail() {
        let c: SacConfig = toml::from_str("gamma = 0.98").unwrap();
        assert_eq!(c.gamma, 0.98);
        assert_eq!(c.hidden_sizes, [256, 256]);
        assert_eq!((c.tau, c.learning_rate, c.batch_size), (0.005, 3e-4, 256));
        assert_eq!(c.target_entropy_for(4), -4.0);
        let err = toml::from_str::<SacConfig>("gama = 0.98")
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown field `gama`"), "{err}");
    }

    #[test]
    fn updates_follow_the_insert_ratio_after_learning_starts() {
        let c = SacConfig {
            learning_starts: 10,
            gradient_steps_per_insert: 0.5,
            ..Default::default()
        };
        let schedule = c.update_schedule();
        assert_eq!(schedule.updates_due(9), 0);
        assert_eq!(schedule.updates_due(10), 0);
        assert_eq!(schedule.updates_due(11), 1);
        assert_eq!(schedule.updates_due(29), 10);
    }
}
