//! The fine-tuning options (`learner::trainer::finetune`): each does what it says, and with all of
//! them off the SAC update is bit for bit the paper's.

use learner::bench::{synthetic_demos, synthetic_replay};
use learner::trainer::finetune::{
    calibrate, scale_target_entropy, AlphaStart, BcLoss, DemoRows, FineTuner, Finetune,
    FinetuneConfig, TargetEntropy,
};
use learner::trainer::sac::cloning::ExpertActions;
use learner::trainer::sac::UpdatePlan;
use learner::trainer::sac::{Sac, SacConfig};

const OBS: usize = 24;
const ACT: usize = 4;

fn small_config(seed: u64) -> SacConfig {
    SacConfig {
        hidden_sizes: vec![32, 32],
        batch_size: 64,
        seed,
        ..Default::default()
    }
}

/// FNV-1a over the bits of a flat tensor's values.
fn digest(tensors: &[&tch::Tensor]) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for t in tensors {
        let values = Vec::<f32>::try_from(&t.detach().view([-1])).expect("f32 values");
        for byte in values.iter().flat_map(|v| v.to_bits().to_le_bytes()) {
            hash = (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    hash
}

/// Parameters of policy, critics, target critics and log α after 50 default updates.
fn default_update_digest() -> u64 {
    tch::set_num_threads(1);
    let mut replay = synthetic_replay(OBS, ACT, 500, 3);
    let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    for _ in 0..50 {
        let batch = replay.sample(64).expect("500 rows stored");
        sac.update(&batch);
    }
    digest(&[
        &sac.policy.params.flat,
        &sac.critic.params.flat,
        &sac.critic_target.params.flat,
        &sac.log_alpha,
    ])
}

fn demos() -> common::demos::DemoSet {
    synthetic_demos(10, 50, OBS, ACT, 11)
}

fn tuner(settings: Finetune) -> FineTuner {
    FineTuner::new(settings, Some(&demos()), 1e-6)
}

fn values(t: &tch::Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(&t.detach().view([-1])).expect("f32 values")
}

/// With every option off, an update through the fine-tuner is `Sac::update`, the paper's update
/// (stable-baselines3's order), to the last bit. When `Sac::update` was split into steps for the
/// options, its 50-update digest here was checked unchanged (0x25c9_5507_7fb2_8b26 on the
/// development machine); the digest is not pinned as a constant because libtorch's CPU kernels may
/// sum in another order on another instruction set.
#[test]
fn the_default_options_leave_the_update_bit_for_bit_the_papers() {
    tch::set_num_threads(1);
    let tuner = tuner(FinetuneConfig::default().resolve());
    let mut replay = synthetic_replay(OBS, ACT, 500, 3);
    let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    for _ in 0..50 {
        let batch = tuner.batch(&mut replay, 64, sac.updates_done).unwrap();
        tuner.update(&mut sac, &batch);
    }
    let through_tuner = digest(&[
        &sac.policy.params.flat,
        &sac.critic.params.flat,
        &sac.critic_target.params.flat,
        &sac.log_alpha,
    ]);
    assert_eq!(through_tuner, default_update_digest());
}

#[test]
fn the_warm_up_freezes_the_policy_and_trains_critics_and_alpha() {
    let tuner = tuner(Finetune {
        critic_warmup_updates: 5,
        ..Finetune::PAPER
    });
    let mut replay = synthetic_replay(OBS, ACT, 500, 3);
    let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    let policy0 = values(&sac.policy.params.flat);
    let (critic0, alpha0) = (values(&sac.critic.params.flat), sac.alpha());
    for _ in 0..5 {
        let batch = tuner.batch(&mut replay, 64, sac.updates_done).unwrap();
        tuner.update(&mut sac, &batch);
    }
    assert_eq!(values(&sac.policy.params.flat), policy0, "the policy moved");
    assert_ne!(values(&sac.critic.params.flat), critic0);
    assert_ne!(sac.alpha(), alpha0);
    let batch = tuner.batch(&mut replay, 64, sac.updates_done).unwrap();
    tuner.update(&mut sac, &batch);
    assert_ne!(
        values(&sac.policy.params.flat),
        policy0,
        "update 6 trains it"
    );
}

#[test]
fn a_demo_share_fills_that_part_of_every_batch_with_demonstration_rows() {
    let mut marked = demos();
    for episode in &mut marked.episodes {
        episode.rewards.fill(99.0);
    }
    let settings = Finetune {
        demo_share: 0.25,
        ..Finetune::PAPER
    };
    let tuner = FineTuner::new(settings, Some(&marked), 1e-6);
    let mut replay = synthetic_replay(OBS, ACT, 500, 3);
    for update in 0..20 {
        let batch = tuner.batch(&mut replay, 256, update).unwrap();
        assert_eq!(batch.len(), 256);
        let from_demos = batch.rewards.iter().filter(|&&r| r == 99.0).count();
        assert_eq!(from_demos, 64, "a quarter of the batch");
        assert!(batch.rewards[192..].iter().all(|&r| r == 99.0));
    }
    // The same update draws the same rows (a resumed run repeats them).
    let again = tuner.batch(&mut synthetic_replay(OBS, ACT, 500, 3), 256, 0);
    assert_eq!(
        again.unwrap().obs[192 * OBS..],
        tuner
            .batch(&mut synthetic_replay(OBS, ACT, 500, 3), 256, 0)
            .unwrap()
            .obs[192 * OBS..]
    );
    // Without demonstrations (the None level) the share does nothing.
    let none = FineTuner::new(settings, None, 1e-6);
    assert!(none
        .batch(&mut replay, 256, 0)
        .unwrap()
        .rewards
        .iter()
        .all(|&r| r != 99.0));
}

/// `−mean log π(a|s)` of the demonstrations under the agent's policy.
fn demo_nll(sac: &Sac) -> f64 {
    let rows = DemoRows::new(&demos(), 0).unwrap();
    let all = rows.all();
    let obs = tch::Tensor::from_slice(&all.obs).view([-1, OBS as i64]);
    let actions = tch::Tensor::from_slice(&all.actions).view([-1, ACT as i64]);
    let expert = ExpertActions::new(&actions, 1e-6);
    tch::no_grad(|| {
        -sac.policy
            .log_density(&obs, &expert.pre_squash, &expert.log_det)
            .mean(tch::Kind::Float)
            .double_value(&[])
    })
}

/// An agent after 200 online updates with a cloning term of weight `bc_weight` (fading over 1,000
/// updates) measured by `bc_loss`.
fn trained_with_cloning_term(bc_weight: f64, bc_loss: BcLoss) -> Sac {
    let tuner = tuner(Finetune {
        bc_weight,
        bc_decay_updates: 1_000,
        bc_loss,
        ..Finetune::PAPER
    });
    trained_200(&tuner).0
}

/// A fresh agent after 200 online updates through `tuner` on the synthetic replay buffer, and
/// that buffer.
fn trained_200(tuner: &FineTuner) -> (Sac, learner::trainer::replay::ReplayBuffer) {
    let mut replay = synthetic_replay(OBS, ACT, 500, 3);
    let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    for _ in 0..200 {
        let batch = tuner.batch(&mut replay, 64, sac.updates_done).unwrap();
        tuner.update(&mut sac, &batch);
    }
    (sac, replay)
}

#[test]
fn the_cloning_term_holds_the_policy_to_the_demonstrations_while_its_weight_lasts() {
    let run =
        |bc_weight: f64| demo_nll(&trained_with_cloning_term(bc_weight, BcLoss::LogLikelihood));
    let (without, with) = (run(0.0), run(10.0));
    assert!(
        with < without - 0.3,
        "NLL of the demonstrations: {with} with the term, {without} without"
    );
}

/// Mean squared error of the policy's mean action on the demonstrations, and its mean log σ there.
fn demo_mean_error_and_log_std(sac: &Sac) -> (f64, f64) {
    let rows = DemoRows::new(&demos(), 0).unwrap();
    let all = rows.all();
    let obs = tch::Tensor::from_slice(&all.obs).view([-1, OBS as i64]);
    let actions = tch::Tensor::from_slice(&all.actions).view([-1, ACT as i64]);
    tch::no_grad(|| {
        let (mean, log_std) = sac.policy.forward(&obs);
        let error = (mean.tanh() - actions).square().mean(tch::Kind::Float);
        (
            error.double_value(&[]),
            log_std.mean(tch::Kind::Float).double_value(&[]),
        )
    })
}

#[test]
fn the_mean_squared_cloning_term_pulls_the_mean_action_and_leaves_sigma_to_sac() {
    let run = |bc_weight: f64, bc_loss: BcLoss| {
        demo_mean_error_and_log_std(&trained_with_cloning_term(bc_weight, bc_loss))
    };
    let (without, _) = run(0.0, BcLoss::MeanSquared);
    let (with, log_std_squared) = run(10.0, BcLoss::MeanSquared);
    let (_, log_std_likelihood) = run(10.0, BcLoss::LogLikelihood);
    assert!(
        with < 0.75 * without,
        "mean-action error on the demonstrations: {with} with the term, {without} without"
    );
    assert!(
        log_std_likelihood < log_std_squared - 0.1,
        "the likelihood term narrows σ (mean log σ {log_std_likelihood}), the squared one does not ({log_std_squared})"
    );
}

#[test]
fn without_alpha_tuning_alpha_stays_where_it_starts() {
    let tuner = tuner(Finetune {
        tune_alpha: false,
        ..Finetune::PAPER
    });
    let mut replay = synthetic_replay(OBS, ACT, 500, 3);
    let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    sac.set_alpha(0.003);
    let policy0 = values(&sac.policy.params.flat);
    for _ in 0..20 {
        let batch = tuner.batch(&mut replay, 64, sac.updates_done).unwrap();
        let metrics = tuner.update(&mut sac, &batch);
        assert!((metrics.alpha / 0.003 - 1.0).abs() < 1e-6, "{metrics:?}");
    }
    assert!((sac.alpha() / 0.003 - 1.0).abs() < 1e-6);
    assert_ne!(values(&sac.policy.params.flat), policy0, "the rest trains");
}

#[test]
fn the_calibration_sets_alpha_and_the_target_entropy_from_the_pretrained_policy() {
    let rows = DemoRows::new(&demos(), 0).unwrap();
    let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    let settings = Finetune {
        alpha_start: AlphaStart::Matched,
        alpha_entropy_share: 0.1,
        target_entropy: TargetEntropy::Pretrained,
        ..Finetune::PAPER
    };
    let done = calibrate(&mut sac, &rows, &settings, 64);
    // An independent estimate of the policy's log-density on the same states.
    let log_probs = sac.sampled_log_probs(&rows.all().obs);
    let n = log_probs.len() as f64;
    let mean_log_prob = log_probs.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let mean_abs_log_prob = log_probs.iter().map(|&v| f64::from(v.abs())).sum::<f64>() / n;
    let reward_scale = rows
        .all()
        .rewards
        .iter()
        .map(|r| f64::from(r.abs()))
        .sum::<f64>()
        / n;
    let entropy = done.target_entropy.expect("set");
    assert!(
        (entropy + mean_log_prob).abs() < 0.05 * mean_log_prob.abs(),
        "{entropy} vs {mean_log_prob}"
    );
    assert_eq!(sac.config.target_entropy, Some(entropy));
    let alpha = done.alpha.expect("set");
    let expected = 0.1 * reward_scale / mean_abs_log_prob;
    assert!(
        (alpha / expected - 1.0).abs() < 0.05,
        "α₀ {alpha}, expected ≈ {expected}"
    );
    assert!((sac.alpha() / alpha - 1.0).abs() < 1e-5);
    assert_eq!(sac.updates_done, 0);
}

#[test]
fn critic_td_pretraining_moves_only_the_critics_and_counts_no_update() {
    let rows = DemoRows::new(&demos(), 0).unwrap();
    let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    let policy0 = values(&sac.policy.params.flat);
    let (critic0, target0, alpha0) = (
        values(&sac.critic.params.flat),
        values(&sac.critic_target.params.flat),
        sac.alpha(),
    );
    let settings = Finetune {
        critic_td_updates: 300,
        ..Finetune::PAPER
    };
    let done = calibrate(&mut sac, &rows, &settings, 64);
    let (first, last) = done.critic_td_loss.expect("updates ran");
    assert!(first.is_finite() && last.is_finite());
    assert!(last < first, "the soft Bellman loss fell: {first} → {last}");
    assert_eq!(values(&sac.policy.params.flat), policy0);
    assert_ne!(values(&sac.critic.params.flat), critic0);
    assert_ne!(
        values(&sac.critic_target.params.flat),
        target0,
        "Polyak steps"
    );
    assert_eq!((sac.alpha(), sac.updates_done), (alpha0, 0));
    assert_eq!(done.alpha, None);
}

/// Mean over both critics and `batch` of `Q(s, ã) − Q(s, a)`, `ã` sampled from the policy: how
/// much more the critics value the policy's actions than the batch's own.
fn policy_advantage(sac: &mut Sac, batch: &common::transitions::Transitions) -> f64 {
    let rows = batch.len() as i64;
    let obs = tch::Tensor::from_slice(&batch.obs).view([rows, OBS as i64]);
    let data = tch::Tensor::from_slice(&batch.actions).view([rows, ACT as i64]);
    let sampled = sac.act(&batch.obs, false);
    let policy = tch::Tensor::from_slice(&sampled).view([rows, ACT as i64]);
    tch::no_grad(|| {
        let gap = sac.critic.forward(&obs, &policy) - sac.critic.forward(&obs, &data);
        gap.mean(tch::Kind::Float).double_value(&[])
    })
}

#[test]
fn the_conservative_penalty_lowers_the_critics_values_of_the_policys_actions() {
    tch::set_num_threads(1);
    let trained = |conservative_weight: f64| {
        // The policy frozen throughout, so both runs value the same policy.
        let tuner = tuner(Finetune {
            critic_warmup_updates: 1_000,
            conservative_weight,
            ..Finetune::PAPER
        });
        let (mut sac, mut replay) = trained_200(&tuner);
        let batch = replay.sample(256).unwrap();
        (
            policy_advantage(&mut sac, &batch),
            values(&sac.policy.params.flat),
        )
    };
    let (plain, policy_plain) = trained(0.0);
    let (conservative, policy_conservative) = trained(1.0);
    assert_eq!(
        policy_plain, policy_conservative,
        "the penalty trains only the critics"
    );
    assert!(
        conservative < plain - 0.01 && conservative < 0.0,
        "the policy's actions valued {conservative:.4} above the data's with the penalty, {plain:.4} without"
    );
    let config: FinetuneConfig = toml::from_str("conservative_weight = 0.5").unwrap();
    assert_eq!(config.resolve().conservative_weight, 0.5);
    assert_eq!(FinetuneConfig::default().resolve().conservative_weight, 0.0);
}

/// Critics after `n` updates of a fresh agent with α set to `alpha`, the policy and α frozen (so
/// that α acts in the critics' target only), the entropy backup on or off.
fn critics_after(n: usize, alpha: f64, backup_entropy: bool) -> Vec<f32> {
    tch::set_num_threads(1);
    let mut replay = synthetic_replay(OBS, ACT, 500, 3);
    let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    sac.set_alpha(alpha);
    let plan = UpdatePlan {
        train_policy: false,
        train_alpha: false,
        backup_entropy,
        ..UpdatePlan::FULL
    };
    for _ in 0..n {
        let batch = replay.sample(64).unwrap();
        sac.update_with(&batch, &plan);
    }
    values(&sac.critic.params.flat)
}

#[test]
fn without_the_entropy_backup_the_critics_learn_as_with_alpha_zero_in_their_target() {
    let without = critics_after(5, 1.0, false);
    // α = 1e-30 adds nothing an f32 can hold to a target of order one.
    assert_eq!(without, critics_after(5, 1e-30, true));
    assert_ne!(
        without,
        critics_after(5, 1.0, true),
        "α = 1 in the target moves them"
    );
    let config = FinetuneConfig {
        backup_entropy: Some(false),
        ..FinetuneConfig::default()
    };
    assert!(!config.resolve().backup_entropy && !config.resolve().is_paper());
}

#[test]
fn the_target_entropy_scale_multiplies_the_configured_target() {
    let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    assert_eq!(scale_target_entropy(&mut sac, &Finetune::PAPER), None);
    assert_eq!(sac.target_entropy(), -(ACT as f64), "−dim(A) by default");
    let half = Finetune {
        target_entropy_scale: 0.5,
        ..Finetune::PAPER
    };
    assert_eq!(scale_target_entropy(&mut sac, &half), Some(-2.0));
    assert_eq!(sac.config.target_entropy, Some(-2.0));
    assert_eq!(sac.target_entropy(), -2.0);
}

/// The policy parameters of a fresh agent after one update on `batch`: without a cloning term, with
/// the Q-filtered likelihood term on `demos`, and with the unfiltered one.
fn policies_after_cloning(
    batch: &common::transitions::Transitions,
    demos: &common::transitions::Transitions,
) -> [Vec<f32>; 3] {
    let cloning = |q_filter| UpdatePlan {
        bc: Some(learner::trainer::sac::BcTerm {
            demos,
            weight: 1.0,
            loss: BcLoss::LogLikelihood,
            action_clip_eps: 1e-6,
            q_filter,
        }),
        ..UpdatePlan::FULL
    };
    [UpdatePlan::FULL, cloning(true), cloning(false)].map(|plan| {
        let mut sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
        sac.update_with(batch, &plan);
        values(&sac.policy.params.flat)
    })
}

#[test]
fn a_q_filtered_cloning_term_ignores_demonstrations_the_critics_do_not_prefer() {
    tch::set_num_threads(1);
    let mut replay = synthetic_replay(OBS, ACT, 500, 3);
    let batch = replay.sample(64).unwrap();
    // Demonstrations that are the policy's own mean actions: the critics prefer no row to the
    // policy's action, so the filtered term keeps nothing.
    let mut demos = replay.sample(64).unwrap();
    let obs = tch::Tensor::from_slice(&demos.obs).view([64, OBS as i64]);
    let fresh = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    let own = tch::no_grad(|| fresh.policy.forward(&obs).0.tanh());
    demos.actions = values(&own);
    let [without_term, filtered, unfiltered] = policies_after_cloning(&batch, &demos);
    assert_eq!(filtered, without_term);
    assert_ne!(unfiltered, without_term, "unfiltered, the term acts");
    let config = FinetuneConfig {
        bc_q_filter: Some(true),
        ..FinetuneConfig::default()
    };
    assert!(config.resolve().bc_q_filter);
}

#[test]
fn a_q_filtered_cloning_term_keeps_the_demonstrations_the_critics_prefer() {
    use tch::{Kind, Tensor};
    tch::set_num_threads(1);
    let mut replay = synthetic_replay(OBS, ACT, 500, 3);
    let batch = replay.sample(64).unwrap();
    let sac = Sac::new(small_config(7), OBS, ACT, tch::Device::Cpu);
    // Half the rows demonstrate the policy's own mean action (never preferred: a tie is not kept);
    // the other half the best of 32 random actions where the critics value it clearly above the
    // policy's own (kept). The filtered term must then differ from both no term and the unfiltered
    // term.
    let mut demos = replay.sample(64).unwrap();
    let obs = Tensor::from_slice(&demos.obs).view([64, OBS as i64]);
    let own = tch::no_grad(|| sac.policy.forward(&obs).0.tanh());
    let min_q =
        |actions: &Tensor| tch::no_grad(|| sac.critic.forward(&obs, actions).amin(0, false));
    let q_own = min_q(&own);
    let mut actions = own.copy();
    let mut best_q = q_own.copy();
    for draw_seed in 11..43 {
        tch::manual_seed(draw_seed);
        let candidate = Tensor::rand([64, ACT as i64], (Kind::Float, tch::Device::Cpu)) * 2.0 - 1.0;
        let q = min_q(&candidate);
        let better = q.gt_tensor(&best_q).unsqueeze(1);
        actions = candidate.where_self(&better, &actions);
        best_q = q.maximum(&best_q);
    }
    let first_half = Tensor::arange(64, (Kind::Int64, tch::Device::Cpu))
        .lt(32)
        .unsqueeze(1);
    let actions = own.where_self(&first_half, &actions);
    let margin = Vec::<f32>::try_from(&(&best_q - &q_own)).unwrap();
    let preferred = margin[32..].iter().filter(|&&m| m > 1e-3).count();
    assert!(
        preferred > 0,
        "some random action beats the policy's own: {margin:?}"
    );
    demos.actions = values(&actions);
    let [without_term, filtered, unfiltered] = policies_after_cloning(&batch, &demos);
    assert_ne!(filtered, without_term, "the preferred demonstrations act");
    assert_ne!(filtered, unfiltered, "the others do not");
}
