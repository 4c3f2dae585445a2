//! A [`Sac`] as a population: building one of P fresh members, taking one member out as a single
//! agent (how a population is checkpointed agent by agent) and stacking single agents back into
//! one population. Every member's networks, Adam moments, α and noise stream sit along the leading
//! member axis of the stacked parameters (`super::networks`).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Tensor};

use super::adam::Adam;
use super::config::SacConfig;
use super::networks::{PolicyNetwork, TwinCritic};
use super::params::FlatParams;
use super::update::Sac;

impl Sac {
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
        )
        .with_dead_band(config.action_dead_band);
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
}

/// What an agent has learnt: networks, α, optimiser states (policy, critics, α) and noise streams.
pub(super) struct Learned {
    policy: PolicyNetwork,
    critic: TwinCritic,
    critic_target: TwinCritic,
    log_alpha: Tensor,
    optimisers: [Adam; 3],
    rngs: Vec<ChaCha8Rng>,
    configs: Vec<SacConfig>,
}
