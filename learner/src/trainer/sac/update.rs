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
//!
//! A [`Sac`] trains P agents at once (a *population*, P = 1 for a single run): every member has its
//! own networks, Adam moments, α and noise stream, all stacked along a leading member axis
//! (`super::networks`), and a batch holds P × B rows, member by member. The loss minimised is the
//! sum of the members' losses, so each member's gradient is exactly its own loss's: a member learns
//! what it would learn alone with its seed, at far less than P times the cost of one.

use common::transitions::Transitions;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tch::{Device, Kind, Tensor};

use super::adam::Adam;

use super::cloning::{BcLoss, BcTerm, ExpertActions};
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

/// What one update trains besides the critics (which always train).
#[derive(Debug, Clone, Copy)]
pub struct UpdatePlan<'a> {
    /// Whether the policy network takes its step (false: frozen, as in a critic warm-up).
    pub train_policy: bool,
    /// Whether the entropy coefficient α takes its step.
    pub train_alpha: bool,
    /// A behaviour-cloning term added to the policy loss.
    pub bc: Option<BcTerm<'a>>,
    /// Weight of a conservative penalty in the critic loss (0: none): `w · mean(Q(s, ã) − Q(s, a))`
    /// for each critic, `ã` the current policy's sampled action for the batch state `s`, `a` the
    /// batch's own action. It lowers the critics' values of the policy's actions against the
    /// actions in the data, so the policy cannot climb an overestimate where there is no data
    /// (CQL, Kumar et al. 2020, with the policy's sample as its only proposal).
    pub conservative_weight: f64,
    /// Whether the critics' target keeps the entropy term `−α log π(a'|s')` (SAC's soft
    /// backup); `false` backs up `min Q'(s', a')` alone, as RLPD and WSRL fine-tune.
    pub backup_entropy: bool,
}

impl UpdatePlan<'_> {
    /// The paper's update: policy, critics and α all train, no extra term.
    pub const FULL: UpdatePlan<'static> = UpdatePlan {
        train_policy: true,
        train_alpha: true,
        bc: None,
        conservative_weight: 0.0,
        backup_entropy: true,
    };
}

/// A batch's columns as tensors, `[P, B, width]` (`[P, B]` for scalars).
struct BatchTensors {
    obs: Tensor,
    actions: Tensor,
    rewards: Tensor,
    next_obs: Tensor,
    not_terminal: Tensor,
}

/// The learner's state for P members: networks, optimisers, counters and the noise streams.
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
    /// `log α` of each member, shape `[P]`.
    pub log_alpha: Tensor,
    /// Adam of the policy network.
    pub policy_opt: Adam,
    /// Adam of the critics.
    pub critic_opt: Adam,
    /// Adam of `log α`.
    pub alpha_opt: Adam,
    /// Updates performed.
    pub updates_done: u64,
    /// The members' noise streams.
    pub rngs: Vec<ChaCha8Rng>,
    /// Each member's own config: `config` with the member's seed and target entropy (the rest of
    /// the hyper-parameters are the population's).
    pub(super) member_configs: Vec<SacConfig>,
    /// Where the tensors live.
    pub device: Device,
}

impl Sac {
    /// A fresh agent; `config.seed` fixes the initial weights and the noise stream.
    pub fn new(config: SacConfig, obs_dim: usize, act_dim: usize, device: Device) -> Self {
        let seed = config.seed;
        Self::population(config, &[seed], obs_dim, act_dim, device)
    }

    /// Sets the target entropy of a single agent (`None`: −dim(A)).
    ///
    /// # Panics
    /// For a population of more than one member (calibrate its members one by one).
    pub fn set_target_entropy(&mut self, target_entropy: Option<f64>) {
        assert_eq!(
            self.members(),
            1,
            "set a population's target entropies member by member"
        );
        self.config.target_entropy = target_entropy;
        self.member_configs[0].target_entropy = target_entropy;
    }

    /// `H̄ + log π` for the α loss: one target entropy for all members, or each member's own,
    /// `log_prob` being `[P, B]`.
    fn entropy_gap(&self, log_prob: &Tensor) -> Tensor {
        let targets: Vec<f64> = self
            .member_configs
            .iter()
            .map(|c| c.target_entropy_for(self.act_dim))
            .collect();
        if targets.iter().all(|&t| t == targets[0]) {
            return log_prob + targets[0];
        }
        let column: Vec<f32> = targets.iter().map(|&t| t as f32).collect();
        log_prob
            + Tensor::from_slice(&column)
                .to_device(self.device)
                .unsqueeze(1)
    }

    /// The target entropy the α tuning aims at (of the first member).
    pub fn target_entropy(&self) -> f64 {
        self.member_configs[0].target_entropy_for(self.act_dim)
    }

    /// The current entropy coefficient α (of the first member).
    pub fn alpha(&self) -> f64 {
        self.log_alpha.exp().double_value(&[0])
    }

    /// Sets the entropy coefficient α of every member (the optimiser state is left as it is).
    pub fn set_alpha(&mut self, alpha: f64) {
        let value =
            Tensor::from_slice(&vec![alpha.ln() as f32; self.members()]).to_device(self.device);
        tch::no_grad(|| self.log_alpha.copy_(&value));
    }

    /// `log π(ã|s)` of actions a single agent's policy samples for `obs` (row-major, `obs_dim` per
    /// row), with noise from the agent's stream; no gradients.
    pub fn sampled_log_probs(&mut self, obs: &[f32]) -> Vec<f32> {
        let (obs, b) = self.single_member_obs(obs);
        let noise = self.noise(b);
        let log_prob = tch::no_grad(|| self.policy.sample(&obs, &noise).log_prob);
        Vec::<f32>::try_from(&log_prob.to_device(Device::Cpu).view([-1]))
            .expect("float log-densities")
    }

    /// One gradient update on a batch sampled from the replay buffer: the paper's update, every
    /// part trained ([`UpdatePlan::FULL`]).
    pub fn update(&mut self, batch: &Transitions) -> UpdateMetrics {
        self.update_with(batch, &UpdatePlan::FULL)
    }

    /// One gradient update of a single agent doing what `plan` says (the fine-tuning options of
    /// `crate::trainer::finetune` freeze the policy network or add a behaviour-cloning term); the
    /// critics always train, and the update counts in [`Sac::updates_done`].
    pub fn update_with(&mut self, batch: &Transitions, plan: &UpdatePlan) -> UpdateMetrics {
        assert_eq!(self.members(), 1, "update_members updates a population");
        self.update_members(batch, plan)[0]
    }

    /// One gradient update of every member: `batch` holds the same number of rows for each member,
    /// member by member (and so do the cloning term's demonstrations); returns each member's
    /// metrics.
    pub fn update_members(&mut self, batch: &Transitions, plan: &UpdatePlan) -> Vec<UpdateMetrics> {
        let t = self.batch_tensors(batch);
        let b = t.obs.size()[1];
        let noise_now = self.noise(b);
        let noise_next = self.noise(b);

        // 1. Current-policy actions, kept with their graph for the policy loss.
        let pi = self.policy.sample(&t.obs, &noise_now);

        // 2. Entropy coefficient α, tuned towards the target entropy H̄.
        let alpha_loss = -(self.log_alpha.unsqueeze(1) * self.entropy_gap(&pi.log_prob.detach()))
            .mean_dim(1, false, None);
        let alpha = self.log_alpha.detach().exp().unsqueeze(1);
        if plan.train_alpha {
            self.alpha_opt
                .minimise(&alpha_loss.sum(Kind::Float), &mut self.log_alpha);
        }

        // 3. Critics against the clipped double-Q soft target (without its entropy term when the
        // plan says so: the backup then uses α = 0).
        let conservative = (plan.conservative_weight > 0.0)
            .then(|| (plan.conservative_weight, pi.action.detach()));
        let backup_alpha = match plan.backup_entropy {
            true => alpha.shallow_clone(),
            false => alpha.zeros_like(),
        };
        let (critic_loss, q) = self.critic_step(&t, &backup_alpha, &noise_next, conservative);

        // 4. Policy: maximise the soft value of its own actions under the updated critics.
        let q_pi = self.critic.forward(&t.obs, &pi.action).amin(1, false);
        let mut policy_loss = (&alpha * &pi.log_prob - q_pi).mean_dim(1, false, None);
        if let Some(bc) = &plan.bc {
            policy_loss += self.cloning_loss(bc) * bc.weight;
        }
        if plan.train_policy {
            self.policy_opt
                .minimise(&policy_loss.sum(Kind::Float), &mut self.policy.params.flat);
        }

        // 5. Polyak averaging of the target critics.
        self.updates_done += 1;
        if self
            .updates_done
            .is_multiple_of(self.config.target_update_interval)
        {
            self.polyak_step();
        }
        let q1_mean = q.select(1, 0).mean_dim(1, false, None);
        let [critic_loss, policy_loss, alpha_loss, alpha, q_mean] = [
            critic_loss,
            policy_loss,
            alpha_loss,
            alpha.view([-1]),
            q1_mean,
        ]
        .map(|t| per_member(&t));
        (0..self.members())
            .map(|p| UpdateMetrics {
                critic_loss: critic_loss[p],
                policy_loss: policy_loss[p],
                alpha_loss: alpha_loss[p],
                alpha: alpha[p],
                q_mean: q_mean[p],
            })
            .collect()
    }

    /// A soft Bellman update of the critics alone (steps 3 and 5 of the update, with the current
    /// policy and α, every update a Polyak step), not counted in [`Sac::updates_done`]: critic
    /// pretraining on demonstrations with SAC's own targets. Returns the critic loss (summed over
    /// the members).
    pub fn critic_td_update(&mut self, batch: &Transitions) -> f64 {
        let t = self.batch_tensors(batch);
        let noise_next = self.noise(t.obs.size()[1]);
        let alpha = self.log_alpha.detach().exp().unsqueeze(1);
        let (critic_loss, _) = self.critic_step(&t, &alpha, &noise_next, None);
        self.polyak_step();
        critic_loss.sum(Kind::Float).double_value(&[])
    }

    /// The batch's columns as `[P, B, width]` tensors on the agent's device.
    fn batch_tensors(&self, batch: &Transitions) -> BatchTensors {
        let p = self.members() as i64;
        assert_eq!(
            batch.len() as i64 % p,
            0,
            "a batch holds the same number of rows for every member"
        );
        let b = batch.len() as i64 / p;
        let column = |v: &[f32], width: usize| {
            Tensor::from_slice(v)
                .view([p, b, width as i64])
                .to_device(self.device)
        };
        BatchTensors {
            obs: column(&batch.obs, self.obs_dim),
            actions: column(&batch.actions, self.act_dim),
            rewards: column(&batch.rewards, 1).view([p, b]),
            next_obs: column(&batch.next_obs, self.obs_dim),
            not_terminal: -column(&batch.terminal, 1).view([p, b]) + 1.0,
        }
    }

    /// Step 3: one Adam step of both critics of every member towards
    /// `r + γ (1 − d) (min_k Q_φ'k(s', a') − α log π(a'|s'))`; returns each member's loss `[P]` and
    /// `Q_φ(s, a)` `[P, 2, B]`.
    fn critic_step(
        &mut self,
        t: &BatchTensors,
        alpha: &Tensor,
        noise_next: &Tensor,
        conservative: Option<(f64, Tensor)>,
    ) -> (Tensor, Tensor) {
        let target = tch::no_grad(|| {
            let next = self.policy.sample(&t.next_obs, noise_next);
            let q_next = self
                .critic_target
                .forward(&t.next_obs, &next.action)
                .amin(1, false)
                - alpha * next.log_prob;
            &t.rewards + &t.not_terminal * q_next * self.config.gamma
        });
        let q = self.critic.forward(&t.obs, &t.actions);
        let critic_loss = (&q - target.unsqueeze(1))
            .square()
            .mean_dim(2, false, None)
            .sum_dim_intlist(1, false, None)
            * 0.5;
        // The loss reported stays the TD loss; the penalty only steers the step.
        let minimised = match conservative {
            Some((weight, policy_actions)) => {
                let q_policy = self.critic.forward(&t.obs, &policy_actions);
                let penalty = (q_policy - &q)
                    .mean_dim(2, false, None)
                    .sum_dim_intlist(1, false, None);
                &critic_loss + penalty * weight
            }
            None => critic_loss.shallow_clone(),
        };
        self.critic_opt
            .minimise(&minimised.sum(Kind::Float), &mut self.critic.params.flat);
        (critic_loss, q)
    }

    /// Step 5: `φ' ← (1 − τ) φ' + τ φ`.
    fn polyak_step(&mut self) {
        let _ = tch::no_grad(|| {
            self.critic_target
                .params
                .flat
                .lerp_(&self.critic.params.flat, self.config.tau)
        });
    }

    /// Each member's cloning loss over its demonstration rows of the term, `[P]`:
    /// `−mean log π(a_demo | s_demo)` or `mean Σ_d (tanh μ_d(s_demo) − a_demo,d)²`.
    fn cloning_loss(&self, bc: &BcTerm) -> Tensor {
        let t = self.batch_tensors(bc.demos);
        let per_row = match bc.loss {
            BcLoss::LogLikelihood => {
                let expert = ExpertActions::new(&t.actions, bc.action_clip_eps);
                -self
                    .policy
                    .log_density(&t.obs, &expert.pre_squash, &expert.log_det)
            }
            BcLoss::MeanSquared => (self.policy.forward(&t.obs).0.tanh() - &t.actions)
                .square()
                .sum_dim_intlist(-1, false, None),
        };
        if !bc.q_filter {
            return per_row.mean_dim(1, false, None);
        }
        let kept = tch::no_grad(|| {
            let own = self.policy.forward(&t.obs).0.tanh();
            let q_demo = self.critic.forward(&t.obs, &t.actions).amin(1, false);
            let q_own = self.critic.forward(&t.obs, &own).amin(1, false);
            q_demo.gt_tensor(&q_own).to_kind(Kind::Float)
        });
        (per_row * kept).mean_dim(1, false, None)
    }

    /// Standard-normal noise `[P, b, act_dim]`, member p's rows from member p's stream.
    fn noise(&mut self, b: i64) -> Tensor {
        let per_member = b as usize * self.act_dim;
        let mut values = Vec::with_capacity(per_member * self.members());
        for rng in &mut self.rngs {
            values.extend((0..per_member).map(|_| -> f32 { StandardNormal.sample(rng) }));
        }
        Tensor::from_slice(&values)
            .view([self.members() as i64, b, self.act_dim as i64])
            .to_device(self.device)
    }

    /// A single agent's observations (row-major, `obs_dim` per row) as a `[1, B, obs_dim]` tensor,
    /// with B.
    fn single_member_obs(&self, obs: &[f32]) -> (Tensor, i64) {
        assert_eq!(
            self.members(),
            1,
            "a population acts through its members' exports"
        );
        let b = (obs.len() / self.obs_dim) as i64;
        let obs = Tensor::from_slice(obs)
            .view([1, b, self.obs_dim as i64])
            .to_device(self.device);
        (obs, b)
    }

    /// A single agent's actions for a batch of observations: `tanh(μ)` when `deterministic`, else
    /// sampled.
    pub fn act(&mut self, obs: &[f32], deterministic: bool) -> Vec<f32> {
        let (obs, b) = self.single_member_obs(obs);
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

/// The values of a `[P]` tensor.
fn per_member(t: &Tensor) -> Vec<f64> {
    Vec::<f64>::try_from(&t.detach().to_device(Device::Cpu).to_kind(Kind::Double))
        .expect("a [P] float tensor")
}
