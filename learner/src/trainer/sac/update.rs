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
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tch::{Device, Kind, Tensor};

use super::adam::Adam;
use serde::{Deserialize, Serialize};

use super::config::SacConfig;
use super::networks::{ExpertActions, FlatParams, PolicyNetwork, TwinCritic};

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

/// What the behaviour-cloning term of the policy loss measures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BcLoss {
    /// `−mean log π(a_demo|s_demo)`, the pretraining loss: it also narrows σ towards the
    /// near-deterministic expert, which lowers the policy's entropy.
    #[default]
    LogLikelihood,
    /// `mean Σ_d (tanh μ_d(s_demo) − a_demo,d)²`, on the mean action only (as TD3+BC's term): σ is
    /// left to SAC's own objective.
    MeanSquared,
}

/// `weight · ℓ` over demonstration rows, added to the policy loss: `ℓ = −mean log π(a|s)` or the
/// mean squared error of the mean action ([`BcLoss`]).
#[derive(Debug, Clone, Copy)]
pub struct BcTerm<'a> {
    /// Demonstration rows, the same number for every member, member by member (only `obs` and
    /// `actions` are used).
    pub demos: &'a Transitions,
    /// The term's weight.
    pub weight: f64,
    /// What the term measures.
    pub loss: BcLoss,
    /// Demonstrated actions are clipped this far inside `[-1, 1]` before `atanh`.
    pub action_clip_eps: f64,
    /// Count only the rows where the critics value the demonstrated action above the policy's
    /// own mean action, `min_k Q_k(s, a_demo) > min_k Q_k(s, tanh μ(s))` (the Q-filter of Nair et
    /// al. 2018); the other rows add nothing (the term is the sum over the kept rows over all
    /// rows, so it shrinks as the policy overtakes the demonstrations).
    pub q_filter: bool,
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
    member_configs: Vec<SacConfig>,
    /// Where the tensors live.
    pub device: Device,
}

impl Sac {
    /// A fresh agent; `config.seed` fixes the initial weights and the noise stream.
    pub fn new(config: SacConfig, obs_dim: usize, act_dim: usize, device: Device) -> Self {
        let seed = config.seed;
        Self::population(config, &[seed], obs_dim, act_dim, device)
    }

    /// A fresh population of `seeds.len()` agents with one config, member p seeded `seeds[p]`
    /// (`config.seed` is not used): member p starts exactly as `Sac::new` with that seed does.
    pub fn population(
        config: SacConfig,
        seeds: &[u64],
        obs_dim: usize,
        act_dim: usize,
        device: Device,
    ) -> Self {
        assert!(!seeds.is_empty(), "a population has at least one member");
        let mut rngs: Vec<ChaCha8Rng> = seeds
            .iter()
            .map(|&s| ChaCha8Rng::seed_from_u64(s))
            .collect();
        let log_std = (config.log_std_min, config.log_std_max);
        let policy = PolicyNetwork::new(
            obs_dim,
            act_dim,
            &config.hidden_sizes,
            log_std,
            &mut rngs,
            device,
        );
        let critic = TwinCritic::new(
            obs_dim,
            act_dim,
            &config.hidden_sizes,
            config.critic_layer_norm,
            &mut rngs,
            device,
        );
        let critic_target = critic.target_copy();
        let log_alpha = Tensor::from_slice(&vec![config.initial_alpha.ln() as f32; seeds.len()])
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
        let optimisers = [
            adam(&policy.params.flat),
            adam(&critic.params.flat),
            adam(&log_alpha),
        ];
        let learned = Learned {
            policy,
            critic,
            critic_target,
            log_alpha,
            optimisers,
            rngs,
            configs: seeds
                .iter()
                .map(|&seed| SacConfig {
                    seed,
                    ..config.clone()
                })
                .collect(),
        };
        Self::assemble(config, (obs_dim, act_dim), device, 0, learned)
    }

    /// An agent of `config` with state `learned` after `updates_done` updates.
    fn assemble(
        config: SacConfig,
        (obs_dim, act_dim): (usize, usize),
        device: Device,
        updates_done: u64,
        learned: Learned,
    ) -> Self {
        let [policy_opt, critic_opt, alpha_opt] = learned.optimisers;
        Self {
            config,
            obs_dim,
            act_dim,
            policy: learned.policy,
            critic: learned.critic,
            critic_target: learned.critic_target,
            log_alpha: learned.log_alpha,
            policy_opt,
            critic_opt,
            alpha_opt,
            updates_done,
            rngs: learned.rngs,
            member_configs: learned.configs,
            device,
        }
    }

    /// Members of the population (1 for a single agent).
    pub fn members(&self) -> usize {
        self.rngs.len()
    }

    /// Member `member` as a single agent (a copy): its networks, α, Adam moments and noise stream,
    /// with the population's config and counters. What it learns from here on is what the member
    /// would have learnt in the population; this is how a population is checkpointed agent by agent.
    pub fn member(&self, member: usize) -> Sac {
        let own = |params: &FlatParams, opt: &Adam| {
            opt.with_moments(
                params.member_part(&opt.m, member),
                params.member_part(&opt.v, member),
            )
        };
        let own_alpha = |t: &Tensor| t.detach().narrow(0, member as i64, 1).copy();
        let target = self.critic_target.params.member_params(member);
        let learned = Learned {
            policy: self
                .policy
                .with_params(self.policy.params.member_params(member)),
            critic: self
                .critic
                .with_params(self.critic.params.member_params(member)),
            critic_target: self.critic_target.with_params(target.detached_copy()),
            log_alpha: own_alpha(&self.log_alpha).set_requires_grad(true),
            optimisers: [
                own(&self.policy.params, &self.policy_opt),
                own(&self.critic.params, &self.critic_opt),
                self.alpha_opt
                    .with_moments(own_alpha(&self.alpha_opt.m), own_alpha(&self.alpha_opt.v)),
            ],
            rngs: vec![self.rngs[member].clone()],
            configs: vec![self.member_configs[member].clone()],
        };
        let dims = (self.obs_dim, self.act_dim);
        let config = self.member_configs[member].clone();
        Self::assemble(config, dims, self.device, self.updates_done, learned)
    }

    /// The population whose member p is the single agent `members[p]`; all of them share the
    /// hyper-parameters (all but the seed and the target entropy), dimensions and update counts,
    /// as the members of one population do.
    ///
    /// # Panics
    /// If `members` is empty or its agents disagree on hyper-parameters, dimensions or counts.
    pub fn from_members(members: &[Sac]) -> Sac {
        let first = &members[0];
        let shared = |c: &SacConfig| SacConfig {
            seed: 0,
            target_entropy: None,
            ..c.clone()
        };
        for m in members {
            assert_eq!(m.members(), 1, "members are single agents");
            assert_eq!(
                shared(&m.config),
                shared(&first.config),
                "members of one population share their hyper-parameters"
            );
            let counts = |s: &Sac| {
                let steps = [s.policy_opt.steps, s.critic_opt.steps, s.alpha_opt.steps];
                (s.obs_dim, s.act_dim, s.updates_done, steps)
            };
            assert_eq!(
                counts(m),
                counts(first),
                "members of one population share dimensions and counts (updates, Adam steps)"
            );
        }
        let stack = |net: fn(&Sac) -> &FlatParams| {
            FlatParams::stacked(&members.iter().map(net).collect::<Vec<_>>())
        };
        let cat = |t: fn(&Sac) -> &Tensor| {
            let parts: Vec<Tensor> = members.iter().map(|m| t(m).detach()).collect();
            Tensor::cat(&parts, 0)
        };
        let stacked_moments = |one: &FlatParams, opt: fn(&Sac) -> &Adam| {
            let moment = |which: fn(&Adam) -> &Tensor| {
                let parts: Vec<Tensor> = members
                    .iter()
                    .map(|m| which(opt(m)).shallow_clone())
                    .collect();
                FlatParams::stack_parts(one, &parts)
            };
            opt(first).with_moments(moment(|a| &a.m), moment(|a| &a.v))
        };
        let learned = Learned {
            policy: first.policy.with_params(stack(|m| &m.policy.params)),
            critic: first.critic.with_params(stack(|m| &m.critic.params)),
            critic_target: first
                .critic_target
                .with_params(stack(|m| &m.critic_target.params).detached_copy()),
            log_alpha: cat(|m| &m.log_alpha).set_requires_grad(true),
            optimisers: [
                stacked_moments(&first.policy.params, |m| &m.policy_opt),
                stacked_moments(&first.critic.params, |m| &m.critic_opt),
                first
                    .alpha_opt
                    .with_moments(cat(|m| &m.alpha_opt.m), cat(|m| &m.alpha_opt.v)),
            ],
            rngs: members.iter().map(|m| m.rngs[0].clone()).collect(),
            configs: members.iter().map(|m| m.config.clone()).collect(),
        };
        first.assemble_like(learned)
    }

    /// An agent with this one's config, dimensions, device and update count, and state `learned`.
    fn assemble_like(&self, learned: Learned) -> Sac {
        let dims = (self.obs_dim, self.act_dim);
        Self::assemble(
            self.config.clone(),
            dims,
            self.device,
            self.updates_done,
            learned,
        )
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

/// What an agent has learnt: networks, α, optimiser states (policy, critics, α) and noise streams.
struct Learned {
    policy: PolicyNetwork,
    critic: TwinCritic,
    critic_target: TwinCritic,
    log_alpha: Tensor,
    optimisers: [Adam; 3],
    rngs: Vec<ChaCha8Rng>,
    configs: Vec<SacConfig>,
}

/// The values of a `[P]` tensor.
fn per_member(t: &Tensor) -> Vec<f64> {
    Vec::<f64>::try_from(&t.detach().to_device(Device::Cpu).to_kind(Kind::Double))
        .expect("a [P] float tensor")
}
