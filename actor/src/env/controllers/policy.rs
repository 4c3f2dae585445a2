//! The learned policy as a controller: the SAC actor MLP of [`common::policy`], deterministic
//! (`a = tanh μ(s)`) or stochastic (`a = tanh(μ + σ ε)`, ε from a per-episode seeded generator).

use std::path::Path;

use anyhow::bail;
use common::env_config::EnvConfig;
use common::policy::MlpPolicy;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Controller, EpisodeStart};
use crate::env::environment::Measurements;

/// A policy network driving the yaws.
#[derive(Debug, Clone)]
pub struct PolicyController {
    policy: MlpPolicy,
    stochastic: bool,
    rng: ChaCha8Rng,
}

impl PolicyController {
    /// Wraps `policy`; refuses one whose dimensions do not match `config`'s observation and action.
    pub fn new(policy: MlpPolicy, stochastic: bool, config: &EnvConfig) -> anyhow::Result<Self> {
        let (obs, act) = (config.observation_dim(), config.action_dim());
        if policy.obs_dim() != obs || policy.act_dim() != act {
            bail!(
                "policy has observation dim {} and action dim {}, the environment needs {obs} and {act}",
                policy.obs_dim(),
                policy.act_dim()
            );
        }
        Ok(Self {
            policy,
            stochastic,
            rng: ChaCha8Rng::seed_from_u64(0),
        })
    }

    /// Loads the weight file at `path` (see [`common::policy`]) and checks its dimensions.
    pub fn load(path: &Path, stochastic: bool, config: &EnvConfig) -> anyhow::Result<Self> {
        let policy = MlpPolicy::load(path)?;
        Self::new(policy, stochastic, config)
            .map_err(|e| anyhow::anyhow!("policy file {}: {e}", path.display()))
    }
}

impl Controller for PolicyController {
    fn name(&self) -> &str {
        "policy"
    }

    fn begin_episode(&mut self, start: &EpisodeStart<'_>) -> anyhow::Result<()> {
        self.rng = ChaCha8Rng::seed_from_u64(start.seed);
        Ok(())
    }

    fn act(&mut self, m: &Measurements<'_>, action: &mut [f32]) {
        let a = if self.stochastic {
            self.policy.act_stochastic(m.obs, &mut self.rng)
        } else {
            self.policy.act_deterministic(m.obs)
        };
        action.copy_from_slice(a);
    }
}
