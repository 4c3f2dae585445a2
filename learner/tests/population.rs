//! A population learner trains every member as it would be trained alone: P agents updated together
//! (stacked weights, batched matrix products) against P single agents with the same seeds and the
//! same batches, also with the fine-tuning options on (each member its own demonstrations and
//! calibration). The test allows 1e-4 of each tensor's scale after 1,000 updates; on the CPU of the
//! development machine (AMD EPYC, MKL, one thread) the two agree bit for bit.

use common::transitions::Transitions;
use learner::bench::synthetic_replay;
use learner::trainer::checkpoint;
use learner::trainer::replay::ReplayBuffer;
use learner::trainer::sac::{Sac, SacConfig, UpdateMetrics, UpdatePlan};
use tch::{Device, Tensor};

const UPDATES: usize = 1_000;
const SEEDS: [u64; 3] = [4, 17, 23];

fn small_config() -> SacConfig {
    SacConfig {
        batch_size: 32,
        hidden_sizes: vec![32, 32],
        ..SacConfig::default()
    }
}

/// Member `p`'s block of every state tensor of a population (or the whole tensor of a single
/// agent, p = 0), flattened.
fn member_state(sac: &Sac, p: usize) -> Vec<Vec<f32>> {
    let mut out = Vec::new();
    for params in [
        &sac.policy.params,
        &sac.critic.params,
        &sac.critic_target.params,
    ] {
        for (name, _) in params.named() {
            out.push(values(&params.member(&name, p)));
        }
    }
    out.push(values(&sac.log_alpha.get(p as i64)));
    out
}

/// The members' batches as one population batch, member by member.
fn stacked(batches: &[Transitions]) -> Transitions {
    let mut all = batches[0].clone();
    for batch in &batches[1..] {
        all.append(batch).unwrap();
    }
    all
}

/// Asserts that member `p` of `population` equals the single agent `single` within 1e-4 of each
/// tensor's scale.
fn assert_member_matches(population: &Sac, p: usize, single: &Sac) {
    let (a, b) = (member_state(population, p), member_state(single, 0));
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        let scale = y.iter().map(|v| v.abs()).fold(0.0f32, f32::max).max(1e-6);
        let worst = x
            .iter()
            .zip(y)
            .map(|(u, v)| (u - v).abs())
            .fold(0.0f32, f32::max);
        assert!(
            worst <= 1e-4 * scale,
            "member {p} tensor #{k}: largest difference {worst} against a scale of {scale}"
        );
    }
}

fn values(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(&t.detach().contiguous().view([-1])).unwrap()
}

#[test]
fn every_member_learns_what_it_would_learn_alone() {
    learner::trainer::torch_setup::set_threads(1);
    let config = small_config();
    let mut replays: Vec<ReplayBuffer> = SEEDS
        .iter()
        .map(|&s| synthetic_replay(24, 4, 400, s))
        .collect();
    let mut population = Sac::population(config.clone(), &SEEDS, 24, 4, Device::Cpu);
    let mut alone: Vec<Sac> = SEEDS
        .iter()
        .map(|&seed| {
            Sac::new(
                SacConfig {
                    seed,
                    ..config.clone()
                },
                24,
                4,
                Device::Cpu,
            )
        })
        .collect();
    for (p, single) in alone.iter().enumerate() {
        assert_eq!(member_state(&population, p), member_state(single, 0));
    }

    let mut last_population: Vec<UpdateMetrics> = Vec::new();
    let mut last_alone: Vec<UpdateMetrics> = Vec::new();
    for _ in 0..UPDATES {
        let batches: Vec<Transitions> = replays
            .iter_mut()
            .map(|r| r.sample(config.batch_size).unwrap())
            .collect();
        last_population = population.update_members(&stacked(&batches), &UpdatePlan::FULL);
        last_alone = alone
            .iter_mut()
            .zip(&batches)
            .map(|(sac, batch)| sac.update(batch))
            .collect();
    }

    for (p, single) in alone.iter().enumerate() {
        assert_member_matches(&population, p, single);
        let (m, n) = (last_population[p], last_alone[p]);
        assert!(
            (m.critic_loss - n.critic_loss).abs() <= 1e-4 * n.critic_loss.abs().max(1e-6),
            "member {p}: {m:?} against {n:?}"
        );
    }
    // The members are different agents, not copies of one.
    assert_ne!(member_state(&population, 0), member_state(&population, 1));
}

/// Every tensor of an agent's state, all members, for exact comparison.
fn full_state(sac: &Sac) -> Vec<Vec<f32>> {
    let mut out: Vec<Vec<f32>> = [
        &sac.policy.params.flat,
        &sac.critic.params.flat,
        &sac.critic_target.params.flat,
        &sac.log_alpha,
    ]
    .into_iter()
    .map(values)
    .collect();
    for opt in [&sac.policy_opt, &sac.critic_opt, &sac.alpha_opt] {
        out.push(values(&opt.m));
        out.push(values(&opt.v));
    }
    out
}

#[test]
fn a_population_checkpointed_agent_by_agent_resumes_bit_for_bit() {
    learner::trainer::torch_setup::set_threads(1);
    let config = small_config();
    let run = |sac: &mut Sac, replays: &mut [ReplayBuffer], updates: usize| {
        let mut last = Vec::new();
        for _ in 0..updates {
            let batches: Vec<Transitions> = replays
                .iter_mut()
                .map(|r| r.sample(config.batch_size).unwrap())
                .collect();
            last = sac.update_members(&stacked(&batches), &UpdatePlan::FULL);
        }
        last
    };
    let fresh_replays = || -> Vec<ReplayBuffer> {
        SEEDS
            .iter()
            .map(|&s| synthetic_replay(24, 4, 400, s))
            .collect()
    };
    let mut straight = Sac::population(config.clone(), &SEEDS, 24, 4, Device::Cpu);
    let mut replays = fresh_replays();
    run(&mut straight, &mut replays, 20);

    // Each member saved as a single agent with its own replay buffer, then loaded and stacked.
    let dirs: Vec<tempfile::TempDir> = SEEDS.iter().map(|_| tempfile::tempdir().unwrap()).collect();
    for (p, dir) in dirs.iter().enumerate() {
        checkpoint::save(dir.path(), &straight.member(p), Some(&replays[p])).unwrap();
    }
    let tail_straight = run(&mut straight, &mut replays, 20);
    let (agents, mut resumed_replays): (Vec<Sac>, Vec<ReplayBuffer>) = dirs
        .iter()
        .map(|dir| {
            let (sac, replay) = checkpoint::load(dir.path(), Device::Cpu).unwrap();
            (sac, replay.expect("saved with its buffer"))
        })
        .unzip();
    let mut resumed = Sac::from_members(&agents);
    let tail_resumed = run(&mut resumed, &mut resumed_replays, 20);

    assert_eq!(tail_straight, tail_resumed, "metrics of the last updates");
    assert_eq!(full_state(&straight), full_state(&resumed));
    assert_eq!(resumed.updates_done, 40);
}

/// With the fine-tuning options on, the members still learn what they would alone: each with its
/// own calibrated α and target entropy, its own demonstrations in its batches and cloning term,
/// and the conservative critic penalty, updated through `FineTuner::update_population`.
#[test]
fn with_fine_tuning_options_every_member_learns_what_it_would_learn_alone() {
    use learner::bench::synthetic_demos;
    use learner::trainer::finetune::{calibrate, DemoRows, FineTuner, Finetune};
    learner::trainer::torch_setup::set_threads(1);
    let config = small_config();
    let settings = Finetune {
        seed: 0,
        // α tuned, so that each member's own target entropy is exercised.
        tune_alpha: true,
        bc_hold_updates: 20,
        bc_decay_updates: 100,
        critic_td_updates: 5,
        critic_warmup_updates: 10,
        conservative_weight: 0.5,
        ..Finetune::SAFE
    };
    let seeds = &SEEDS[..2];
    let mut alone = Vec::new();
    let mut tuners = Vec::new();
    for (p, &seed) in seeds.iter().enumerate() {
        let own = SacConfig {
            seed,
            ..config.clone()
        };
        let mut sac = Sac::new(own, 24, 4, Device::Cpu);
        let demos = synthetic_demos(4, 30, 24, 4, 50 + p as u64);
        let rows = DemoRows::new(&demos, settings.seed).unwrap();
        calibrate(&mut sac, &rows, &settings, config.batch_size);
        alone.push(sac);
        tuners.push(FineTuner::new(settings, Some(&demos), 1e-6));
    }
    let mut replays: Vec<ReplayBuffer> = seeds
        .iter()
        .map(|&s| synthetic_replay(24, 4, 400, s))
        .collect();
    let mut population_replays: Vec<ReplayBuffer> = seeds
        .iter()
        .map(|&s| synthetic_replay(24, 4, 400, s))
        .collect();
    assert_ne!(
        alone[0].config.target_entropy, alone[1].config.target_entropy,
        "each member calibrated on its own demonstrations"
    );
    let members: Vec<Sac> = alone.iter().map(|s| s.member(0)).collect();
    let mut population = Sac::from_members(&members);
    for _ in 0..150 {
        let u = population.updates_done;
        let batches: Vec<Transitions> = tuners
            .iter()
            .zip(&mut population_replays)
            .map(|(t, r)| t.batch(r, config.batch_size, u).unwrap())
            .collect();
        let refs: Vec<&FineTuner> = tuners.iter().collect();
        FineTuner::update_population(&refs, &mut population, &stacked(&batches));
        for ((sac, tuner), replay) in alone.iter_mut().zip(&tuners).zip(&mut replays) {
            let batch = tuner
                .batch(replay, config.batch_size, sac.updates_done)
                .unwrap();
            tuner.update(sac, &batch);
        }
    }
    for (p, single) in alone.iter().enumerate() {
        assert_member_matches(&population, p, single);
        // Checkpointed as a member, each agent keeps its own target entropy and seed.
        assert_eq!(population.member(p).config, single.config);
    }
}
