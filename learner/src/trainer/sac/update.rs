//! The SAC agent and its gradient update, in the order stable-baselines3 performs it.
//!
//! For a batch `(s, a, r, s', d)` (`d` = terminal; time-limit truncation is not terminal):
//! 1. sample `ã ~ π_ψ(·|s)` with its log-density (reparameterised, kept for step 4);
//! 2. entropy coefficient: `J(α) = −log α · (log π(ã|s) + H̄)`, `H̄ = −dim(A)` by default;
//! 3. critics: `y = r + γ (1 − d) (min_k Q_φ'k(s', a') − α log π(a'|s'))`, `a' ~ π_ψ(·|s')`, without
//!    gradients; `J(φ) = ½ Σ_k mean (Q_φk(s, a) − y)²`;
//! 4. policy: `J(ψ) = mean(α log π(ã|s) − min_k Q_φk(s, ã))`;
//! 5. targets: `φ' ← (1 − τ) φ' + τ φ` every `target_update_interval` updates.
//!
//! All randomness (initial weights, the noise `ε`) comes from one seeded ChaCha stream owned by the
//! agent, so a checkpoint that stores the stream's position resumes bit-identically.

use common::transitions::Transitions;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tch::{Device, Kind, Tensor};

use super::adam::Adam;
use super::config::SacConfig;
use super::networks::{PolicyNetwork, TwinCritic};

/// Scalars of one update, namespaced like the metrics they become (`losses/critic`, …).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateMetrics {
    /// `losses/critic`: `J(φ)`.
    pub critic_loss: f64,
    /// `losses/policy`: `J(ψ)`.
    pub policy_loss: f64,
    /// `losses/alpha`: `J(α)`.
    pub alpha_loss: f64,
    /// `charts/alpha`: α used in this update.
    pub alpha: f64,
    /// `charts/q_mean`: mean of `Q_φ1(s, a)` over the batch.
    pub q_mean: f64,
}

/// The learner's state: networks, optimisers, counters and the noise stream.
#[derive(Debug)]
pub struct Sac {
    /// Hyper-parameters.
    pub config: SacConfig,
    /// Observation dimension.
    pub obs_dim: usize,
    /// Action dimension.
    pub act_dim: usize,
    /// The policy `π_ψ`.
    pub policy: PolicyNetwork,
    /// The twin critics `Q_φ1, Q_φ2`.
    pub critic: TwinCritic,
    /// Their Polyak-averaged targets `Q_φ'1, Q_φ'2`.
    pub critic_target: TwinCritic,
    /// `log α`, shape `[1]`.
    pub log_alpha: Tensor,
    /// Adam of the policy network.
    pub policy_opt: Adam,
    /// Adam of the critics.
    pub critic_opt: Adam,
    /// Adam of `log α`.
    pub alpha_opt: Adam,
    /// Updates performed.
    pub updates_done: u64,
    /// The noise stream.
    pub rng: ChaCha8Rng,
    /// Where the tensors live.
    pub device: Device,
}

impl Sac {
    /// A fresh agent; `config.seed` fixes the initial weights and the noise stream.
    pub fn new(config: SacConfig, obs_dim: usize, act_dim: usize, device: Device) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let log_std = (config.log_std_min, config.log_std_max);
        let policy = PolicyNetwork::new(
            obs_dim,
            act_dim,
            &config.hidden_sizes,
            log_std,
            &mut rng,
            device,
        );
        let critic = TwinCritic::new(obs_dim, act_dim, &config.hidden_sizes, &mut rng, device);
        let critic_target = critic.target_copy();
        let log_alpha = Tensor::from_slice(&[config.initial_alpha.ln() as f32])
            .to_device(device)
            .set_requires_grad(true);
        let adam = |p: &Tensor| {
            Adam::new(
                p,
                config.learning_rate,
                (config.adam_beta1, config.adam_beta2),
                config.adam_eps,
            )
        };
        let (policy_opt, critic_opt, alpha_opt) = (
            adam(&policy.params.flat),
            adam(&critic.params.flat),
            adam(&log_alpha),
        );
        Self {
            config,
            obs_dim,
            act_dim,
            policy,
            critic,
            critic_target,
            log_alpha,
            policy_opt,
            critic_opt,
            alpha_opt,
            updates_done: 0,
            rng,
            device,
        }
    }

    /// The current entropy coefficient α.
    pub fn alpha(&self) -> f64 {
        self.log_alpha.exp().double_value(&[0])
    }

    /// One gradient update on a batch sampled from the replay buffer.
    pub fn update(&mut self, batch: &Transitions) -> UpdateMetrics {
        let b = batch.len() as i64;
        let column = |v: &[f32], width: usize| {
            Tensor::from_slice(v)
                .view([b, width as i64])
                .to_device(self.device)
        };
        let (obs, actions) = (
            column(&batch.obs, self.obs_dim),
            column(&batch.actions, self.act_dim),
        );
        let (rewards, next_obs) = (
            column(&batch.rewards, 1).view([b]),
            column(&batch.next_obs, self.obs_dim),
        );
        let not_terminal = -column(&batch.terminal, 1).view([b]) + 1.0;
        let noise_now = self.noise(b);
        let noise_next = self.noise(b);

        // 1. Current-policy actions, kept with their graph for the policy loss.
        let pi = self.policy.sample(&obs, &noise_now);

        // 2. Entropy coefficient α, tuned towards the target entropy H̄.
        let target_entropy = self.config.target_entropy_for(self.act_dim);
        let alpha_loss =
            -(&self.log_alpha * (pi.log_prob.detach() + target_entropy)).mean(Kind::Float);
        let alpha = self.log_alpha.detach().exp();
        self.alpha_opt.minimise(&alpha_loss, &mut self.log_alpha);

        // 3. Critics against the clipped double-Q soft target.
        let target = tch::no_grad(|| {
            let next = self.policy.sample(&next_obs, &noise_next);
            let q_next = self
                .critic_target
                .forward(&next_obs, &next.action)
                .amin(0, false)
                - &alpha * next.log_prob;
            rewards + not_terminal * q_next * self.config.gamma
        });
        let q = self.critic.forward(&obs, &actions);
        let critic_loss = (&q - target.unsqueeze(0))
            .square()
            .mean_dim(1, false, None)
            .sum(Kind::Float)
            * 0.5;
        self.critic_opt
            .minimise(&critic_loss, &mut self.critic.params.flat);

        // 4. Policy: maximise the soft value of its own actions under the updated critics.
        let q_pi = self.critic.forward(&obs, &pi.action).amin(0, false);
        let policy_loss = (&alpha * &pi.log_prob - q_pi).mean(Kind::Float);
        self.policy_opt
            .minimise(&policy_loss, &mut self.policy.params.flat);

        // 5. Polyak averaging of the target critics.
        self.updates_done += 1;
        if self
            .updates_done
            .is_multiple_of(self.config.target_update_interval)
        {
            let _ = tch::no_grad(|| {
                self.critic_target
                    .params
                    .flat
                    .lerp_(&self.critic.params.flat, self.config.tau)
            });
        }
        UpdateMetrics {
            critic_loss: critic_loss.double_value(&[]),
            policy_loss: policy_loss.double_value(&[]),
            alpha_loss: alpha_loss.double_value(&[]),
            alpha: alpha.double_value(&[0]),
            q_mean: q.get(0).mean(Kind::Float).double_value(&[]),
        }
    }

    /// Standard-normal noise `[b, act_dim]` from the agent's stream.
    fn noise(&mut self, b: i64) -> Tensor {
        let values: Vec<f32> = (0..b as usize * self.act_dim)
            .map(|_| StandardNormal.sample(&mut self.rng))
            .collect();
        Tensor::from_slice(&values)
            .view([b, self.act_dim as i64])
            .to_device(self.device)
    }

    /// Actions for a batch of observations: `tanh(μ)` when `deterministic`, else sampled.
    pub fn act(&mut self, obs: &[f32], deterministic: bool) -> Vec<f32> {
        let b = (obs.len() / self.obs_dim) as i64;
        let obs = Tensor::from_slice(obs)
            .view([b, self.obs_dim as i64])
            .to_device(self.device);
        let action = if deterministic {
            tch::no_grad(|| self.policy.forward(&obs).0.tanh())
        } else {
            let noise = self.noise(b);
            tch::no_grad(|| self.policy.sample(&obs, &noise).action)
        };
        Vec::<f32>::try_from(&action.to_device(Device::Cpu).view([-1])).expect("float actions")
    }

    /// Writes the policy network in `common`'s policy weight format.
    pub fn export_policy(&self, path: &std::path::Path) -> Result<(), common::policy::PolicyError> {
        common::policy::write_weights(path, &self.policy.export())
    }
}
