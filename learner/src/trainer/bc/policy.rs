//! Policy behaviour cloning, the paper's Algorithm 1 (§2.4.1; its "actor pretraining").
//!
//! The expert's actions `a ∈ [-1, 1]` (scale 1, bias 0, so `log|scale| = 0`) are clipped into
//! `[−1 + ε, 1 − ε]` and inverted through the squashing, `â = atanh(a)`. Their log-likelihood under the
//! policy's Gaussian with the change-of-variables correction is
//! `log p(a|s) = Σ_d [log N(â_d; μ_d(s), σ_d(s)) − log(1 − tanh² â_d)]`,
//! and the loss is its negative mean over a mini-batch, `L_BC = −(1/N_B) Σ_j log p(a_j|s_j)`.
//! Adam (lr 3e-5) for up to 200 epochs, early stopping on the validation loss with patience 5, best
//! parameters restored. Since `tanh² â = a²` for the clipped action, the correction is computed once
//! per step as `log(1 − a²)`.

use common::demos::DemoSet;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};

use super::error::BcError;
use super::fit::{fit, FitSettings, Split};
use super::{phase_rng, stack, LossCurve};
use crate::trainer::sac::cloning::ExpertActions;
use crate::trainer::sac::networks::PolicyNetwork;

/// Settings of policy behaviour cloning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyBcConfig {
    /// Adam learning rate. Paper: 3e-5.
    pub learning_rate: f64,
    /// Mini-batch size. The paper does not state it; 64, as for its critic pretraining.
    pub batch_size: usize,
    /// Maximum epochs `E_max`. Paper: 200.
    pub max_epochs: usize,
    /// Epochs without validation improvement before stopping, `P_early`. Paper: 5.
    pub patience: usize,
    /// Share of the steps held out for validation. Paper: 0.2 (80/20 split).
    pub validation_fraction: f64,
    /// Expert actions are clipped into `[−1 + ε, 1 − ε]` before `atanh`.
    pub action_clip_eps: f64,
    /// Seed of the split and of the shuffling. In a run this is the per-stream seed, mixed with the run
    /// seed (`RunConfig::with_agent_seeds`); default 0.
    pub seed: u64,
}

impl Default for PolicyBcConfig {
    fn default() -> Self {
        Self {
            learning_rate: 3e-5,
            batch_size: 64,
            max_epochs: 200,
            patience: 5,
            validation_fraction: 0.2,
            action_clip_eps: 1e-6,
            seed: 0,
        }
    }
}

/// What policy behaviour cloning achieved.
#[derive(Debug, Clone)]
pub struct PolicyBcReport {
    /// `L_BC` per epoch (negative log-likelihood per step).
    pub curve: LossCurve,
    /// Mean absolute difference `|tanh(μ(s)) − a|` over the validation steps and action dimensions,
    /// with the restored parameters.
    pub validation_action_error: f64,
}

/// Trains `policy` to imitate the demonstrations; the best epoch's parameters are left in `policy`.
/// `keep_going` is asked before every epoch; once it answers false the fit ends there.
pub fn pretrain_policy(
    policy: &mut PolicyNetwork,
    demos: &DemoSet,
    config: &PolicyBcConfig,
    device: Device,
    keep_going: &dyn Fn() -> bool,
) -> Result<PolicyBcReport, BcError> {
    let mut rng = phase_rng(config.seed);
    let obs = stack(demos, |e| &e.obs, demos.obs_dim, device);
    let expert = stack(demos, |e| &e.actions, demos.act_dim, device);
    let targets = ExpertActions::new(&expert, config.action_clip_eps);
    let mut split = Split::new(demos.steps(), config.validation_fraction, &mut rng)?;
    let val = Tensor::from_slice(&split.validation).to_device(device);
    let nll = |policy: &PolicyNetwork, rows: &Tensor| {
        let picked = targets.select(rows);
        -policy
            .log_density(
                &obs.index_select(0, rows),
                &picked.pre_squash,
                &picked.log_det,
            )
            .mean(Kind::Float)
    };

    let settings = FitSettings {
        phase: "bc/policy",
        learning_rate: config.learning_rate,
        batch_size: config.batch_size,
        max_epochs: config.max_epochs,
        patience: config.patience,
    };
    let curve = fit(
        policy, nll, &mut split, &mut rng, device, &settings, keep_going,
    );
    let validation_action_error = tch::no_grad(|| {
        let (mean, _) = policy.forward(&obs.index_select(0, &val));
        (mean.tanh() - expert.index_select(0, &val))
            .abs()
            .mean(Kind::Float)
            .double_value(&[])
    });
    Ok(PolicyBcReport {
        curve,
        validation_action_error,
    })
}
