//! Behaviour-cloning pretraining of the SAC policy network and critics on expert demonstrations
//! (paper §2.4; the paper's "actor pretraining" is the policy part).
//!
//! * [`policy`]: maximum likelihood of the expert's actions under the squashed Gaussian
//!   (Algorithm 1).
//! * [`critic`]: regression of both critics on the discounted expert returns `G_t`.
//! * [`dagger`]: the optional labelling rounds after the first cloning.
//!
//! Both share the procedure here: the demonstrations are flattened into steps, split 80/20 at random
//! into training and validation sets, trained epoch by epoch on shuffled mini-batches with Adam, and
//! stopped once the validation loss has not improved for `patience` epochs; the parameters of the best
//! epoch are restored. Every epoch's training and validation losses are recorded in a [`LossCurve`].

pub mod critic;
pub mod dagger;
pub mod error;
mod fit;
pub mod policy;

use common::demos::DemoSet;
use common::transitions::Transitions;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Tensor};

use crate::trainer::sac::Sac;

pub use critic::{discounted_returns, pretrain_critics, CriticBcConfig, CriticBcReport};
pub use error::BcError;
pub use policy::{pretrain_policy, PolicyBcConfig, PolicyBcReport};

/// Settings of both pretraining phases.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PretrainConfig {
    /// Policy behaviour cloning.
    pub policy: PolicyBcConfig,
    /// Critic return regression.
    pub critic: CriticBcConfig,
    /// The range `[lo, hi]` (degrees) the initial yaws of the demonstration episodes are drawn
    /// from, instead of `env.sampling.initial_yaw_range_deg` (which online episodes keep). Wide
    /// starts, e.g. `[-45, 45]`, show the expert bringing the yaws back from where the cloned
    /// policy drifts to (docs/training.md, "Where the cloned policy loses"). Default: unset, the
    /// environment's range (the paper's ±15°).
    pub initial_yaw_range_deg: Option<[f64; 2]>,
    /// DAgger rounds after the first cloning ([`dagger`]); none by default.
    pub dagger: dagger::DaggerConfig,
}

impl PretrainConfig {
    /// Policy versions pretraining publishes before the pretrained policy of a run with
    /// `demo_episodes` demonstrations: one per DAgger round (each round's labelling episodes run
    /// the policy cloned before it), none without demonstrations.
    pub fn published_versions(&self, demo_episodes: u64) -> u64 {
        match demo_episodes {
            0 => 0,
            _ => self.dagger.rounds,
        }
    }
}

/// What [`pretrain`] did.
#[derive(Debug, Clone)]
pub struct PretrainReport {
    /// The policy phase.
    pub policy: PolicyBcReport,
    /// The critic phase.
    pub critic: CriticBcReport,
}

/// Pretrains the agent's policy network, then its critics (copied into the target critics). Each
/// phase stops early, with its best epoch so far restored, once `keep_going` answers false (it is
/// asked before every epoch); the critics are then not trained at all.
pub fn pretrain(
    sac: &mut Sac,
    demos: &DemoSet,
    config: &PretrainConfig,
    keep_going: &dyn Fn() -> bool,
) -> Result<PretrainReport, BcError> {
    if demos.obs_dim != sac.obs_dim || demos.act_dim != sac.act_dim {
        return Err(BcError::Dims {
            demo_obs: demos.obs_dim,
            demo_act: demos.act_dim,
            agent_obs: sac.obs_dim,
            agent_act: sac.act_dim,
        });
    }
    let policy = pretrain_policy(
        &mut sac.policy,
        demos,
        &config.policy,
        sac.device,
        keep_going,
    )?;
    let critic = pretrain_critics(
        &mut sac.critic,
        &mut sac.critic_target,
        demos,
        &config.critic,
        sac.device,
        keep_going,
    )?;
    Ok(PretrainReport { policy, critic })
}

/// Per-epoch losses of one pretraining phase.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LossCurve {
    /// Mean training mini-batch loss of each epoch.
    pub train: Vec<f64>,
    /// Validation loss after each epoch.
    pub validation: Vec<f64>,
    /// The epoch (1-based) whose parameters were restored.
    pub best_epoch: usize,
}

impl LossCurve {
    /// The restored epoch's validation loss (infinite when no epoch ran or none was finite).
    pub fn best_validation(&self) -> f64 {
        let best = self
            .best_epoch
            .checked_sub(1)
            .and_then(|i| self.validation.get(i));
        best.copied().unwrap_or(f64::INFINITY)
    }
}

/// Stacks a column of every episode into one `[steps, width]` tensor.
pub(crate) fn stack(
    demos: &DemoSet,
    column: impl Fn(&Transitions) -> &[f32],
    width: usize,
    device: Device,
) -> Tensor {
    let values: Vec<f32> = demos
        .episodes
        .iter()
        .flat_map(|e| column(e).iter().copied())
        .collect();
    Tensor::from_slice(&values)
        .view([-1, width as i64])
        .to_device(device)
}

/// A seeded RNG for a phase.
pub(crate) fn phase_rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}
