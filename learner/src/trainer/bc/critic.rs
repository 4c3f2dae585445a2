//! Critic pretraining on the expert's discounted returns (paper §2.4.2).
//!
//! For each demonstration episode, `G_t = Σ_{k=t}^{T} λ^{k−t} r_k` (λ = 0.99), computed backwards as
//! `G_t = r_t + λ G_{t+1}`. Both critics regress `Q_φk(s_t, a_t^expert)` on the normalised targets
//! `ĝ_t = (G_t − μ_G) / σ_G` (μ_G, σ_G over the training steps) with the summed mean-squared error,
//! Adam (lr 1e-3), batch 64 and the policy's early stopping.
//!
//! # Why the normalisation is folded back into the last layer
//! The normalised targets make the regression well conditioned whatever the reward scale, but SAC's
//! Bellman targets `r + γ Q'(s', a')` are in return units. A critic left in normalised units would
//! meet targets off by the affine map `G = σ_G ĝ + μ_G` at the first SAC update, its loss would be
//! dominated by that mismatch and the pretraining would be washed out. The map is affine and the last
//! layer is linear, so it folds in exactly: `W ← σ_G W`, `b ← σ_G b + μ_G` makes the same network
//! output `σ_G ĝ + μ_G` with no wrapper and no extra state. The target critics are then set equal to
//! the pretrained critics, so that the first bootstrapped targets use the pretrained values rather
//! than those of a random network.

use common::demos::DemoSet;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};

use super::error::BcError;
use super::fit::{fit, FitSettings, Split};
use super::{phase_rng, stack, LossCurve};
use crate::trainer::sac::networks::TwinCritic;

/// Settings of critic pretraining.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CriticBcConfig {
    /// Discount λ of the returns `G_t`. Paper: 0.99.
    pub lambda: f64,
    /// Adam learning rate. Paper: 1e-3.
    pub learning_rate: f64,
    /// Mini-batch size. Paper: 64.
    pub batch_size: usize,
    /// Maximum epochs. Paper: 200 (as for the policy).
    pub max_epochs: usize,
    /// Early-stopping patience in epochs. Paper: 5.
    pub patience: usize,
    /// Share of the steps held out for validation. Paper: 0.2.
    pub validation_fraction: f64,
    /// Seed of the split and of the shuffling. In a run this is the per-stream seed, mixed with the run
    /// seed (`RunConfig::with_agent_seeds`); default 0.
    pub seed: u64,
}

impl Default for CriticBcConfig {
    fn default() -> Self {
        Self {
            lambda: 0.99,
            learning_rate: 1e-3,
            batch_size: 64,
            max_epochs: 200,
            patience: 5,
            validation_fraction: 0.2,
            seed: 0,
        }
    }
}

/// What critic pretraining achieved.
#[derive(Debug, Clone)]
pub struct CriticBcReport {
    /// Summed MSE of both critics in normalised units, per epoch.
    pub curve: LossCurve,
    /// Mean μ_G of the training returns.
    pub return_mean: f64,
    /// Standard deviation σ_G of the training returns.
    pub return_std: f64,
    /// Coefficient of determination of the weaker critic on the validation steps, in return units.
    pub validation_r2: f64,
}

/// `G_t` of every step, episode by episode, in the order of the demonstration file.
pub fn discounted_returns(demos: &DemoSet, lambda: f64) -> Vec<f32> {
    let mut out = Vec::with_capacity(demos.steps());
    for episode in &demos.episodes {
        let mut g = 0.0f64;
        let mut returns: Vec<f32> = episode
            .rewards
            .iter()
            .rev()
            .map(|&r| {
                g = r as f64 + lambda * g;
                g as f32
            })
            .collect();
        returns.reverse();
        out.extend(returns);
    }
    out
}

/// Fits both critics to the expert returns, folds the normalisation into them and copies them into
/// `target`. `keep_going` is asked before every epoch; once it answers false the fit ends there.
pub fn pretrain_critics(
    critic: &mut TwinCritic,
    target: &mut TwinCritic,
    demos: &DemoSet,
    config: &CriticBcConfig,
    device: Device,
    keep_going: &dyn Fn() -> bool,
) -> Result<CriticBcReport, BcError> {
    let mut rng = phase_rng(config.seed);
    let obs = stack(demos, |e| &e.obs, demos.obs_dim, device);
    let actions = stack(demos, |e| &e.actions, demos.act_dim, device);
    let returns = Tensor::from_slice(&discounted_returns(demos, config.lambda)).to_device(device);
    let mut split = Split::new(demos.steps(), config.validation_fraction, &mut rng)?;
    let val = Tensor::from_slice(&split.validation).to_device(device);

    let train_returns = returns
        .index_select(0, &Tensor::from_slice(&split.train).to_device(device))
        .to_kind(Kind::Double);
    let return_mean = train_returns.mean(Kind::Double).double_value(&[]);
    let std = train_returns.std(false).double_value(&[]);
    if !std.is_finite() {
        return Err(BcError::NonFiniteReturns);
    }
    // Constant returns: any scale works; 1 avoids dividing by zero.
    let return_std = if std > 1e-12 { std } else { 1.0 };
    let normalised = (&returns - return_mean) / return_std;
    let mse = |critic: &TwinCritic, rows: &Tensor| {
        let q = critic.forward(&obs.index_select(0, rows), &actions.index_select(0, rows));
        (q - normalised.index_select(0, rows).unsqueeze(0))
            .square()
            .mean_dim(1, false, None)
            .sum(Kind::Float)
    };

    let settings = FitSettings {
        phase: "bc/critic",
        learning_rate: config.learning_rate,
        batch_size: config.batch_size,
        max_epochs: config.max_epochs,
        patience: config.patience,
    };
    let curve = fit(
        critic, mse, &mut split, &mut rng, device, &settings, keep_going,
    );
    critic.fold_output_affine(return_std, return_mean);
    target.params.copy_from(&critic.params.flat);

    let validation_r2 = tch::no_grad(|| {
        let q = critic
            .forward(&obs.index_select(0, &val), &actions.index_select(0, &val))
            .to_kind(Kind::Double);
        let g = returns.index_select(0, &val).to_kind(Kind::Double);
        let ss_tot = (&g - g.mean(Kind::Double)).square().sum(Kind::Double);
        let ss_res = (q - g.unsqueeze(0))
            .square()
            .sum_dim_intlist(1, false, Kind::Double);
        (-(ss_res / ss_tot) + 1.0).min().double_value(&[])
    });
    Ok(CriticBcReport {
        curve,
        return_mean,
        return_std,
        validation_r2,
    })
}
