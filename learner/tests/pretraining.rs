//! Behaviour cloning learns: the policy imitates a known deterministic expert, the critics fit
//! returns, and the pretrained agent reads its demonstrations from the `common::demos` file format.

use common::demos::DemoSet;
use common::transitions::{StepEnd, Transitions};
use learner::bench::synthetic_demos;
use learner::trainer::bc::{self, discounted_returns, PretrainConfig};
use learner::trainer::sac::{Sac, SacConfig};
use rand::{Rng, SeedableRng};
use tch::{Device, Tensor};

/// Episodes whose reward is a per-episode level `c` (plus a small action term), so that the return
/// `G_t = c (1 − λ^{T−t}) / (1 − λ)` is a smooth function of the observation `[c, (T − t)/T, noise]`.
fn level_episodes(episodes: usize, steps: usize, seed: u64) -> DemoSet {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut set = DemoSet {
        obs_dim: 3,
        act_dim: 1,
        episodes: Vec::new(),
    };
    for _ in 0..episodes {
        let c: f32 = rng.gen_range(-1.0..1.0);
        let mut episode = Transitions::new(3, 1);
        let obs_at = |t: usize, rng: &mut rand_chacha::ChaCha8Rng| {
            [
                c,
                (steps - t) as f32 / steps as f32,
                rng.gen_range(-1.0..1.0),
            ]
        };
        let mut s = obs_at(0, &mut rng);
        for t in 0..steps {
            let a = (0.8 * c).tanh();
            let next = obs_at(t + 1, &mut rng);
            episode.push(
                &s,
                &[a],
                c + 0.1 * a,
                &next,
                StepEnd::time_limit(t + 1 == steps),
            );
            s = next;
        }
        set.episodes.push(episode);
    }
    set
}

#[test]
fn returns_are_discounted_backwards_within_each_episode() {
    let mut a = Transitions::new(1, 1);
    for r in [1.0, 2.0, 4.0] {
        a.push(&[0.0], &[0.0], r, &[0.0], StepEnd::Continues);
    }
    let mut b = Transitions::new(1, 1);
    b.push(&[0.0], &[0.0], 5.0, &[0.0], StepEnd::Truncated);
    let set = DemoSet {
        obs_dim: 1,
        act_dim: 1,
        episodes: vec![a, b],
    };
    let g = discounted_returns(&set, 0.5);
    assert_eq!(g, [1.0 + 0.5 * 2.0 + 0.25 * 4.0, 2.0 + 0.5 * 4.0, 4.0, 5.0]);
}

#[test]
fn policy_cloning_recovers_a_deterministic_expert() {
    learner::trainer::torch_setup::set_threads(1);
    // The file the environment will write, read back as behaviour cloning reads it.
    let path_dir = tempfile::tempdir().unwrap();
    let path = path_dir.path().join("bc-demos.bin");
    synthetic_demos(20, 100, 8, 2, 4).write(&path).unwrap();
    let demos = DemoSet::read(&path).unwrap();

    let mut sac = Sac::new(
        SacConfig {
            seed: 1,
            ..SacConfig::default()
        },
        8,
        2,
        Device::Cpu,
    );
    let config = PretrainConfig::default();
    let report = bc::pretrain_policy(
        &mut sac.policy,
        &demos,
        &config.policy,
        Device::Cpu,
        &|| true,
    )
    .unwrap();
    let curve = &report.curve;
    println!(
        "policy BC: {} epochs, best {} (val NLL {:.3} from {:.3}), action error {:.4}",
        curve.validation.len(),
        curve.best_epoch,
        curve.best_validation(),
        curve.validation[0],
        report.validation_action_error
    );
    assert!(
        report.validation_action_error < 0.05,
        "mean action error {}",
        report.validation_action_error
    );
    // A likelihood well above that of a unit-width Gaussian (NLL ≈ 2.8 for 2 dims) at the right mean.
    assert!(
        curve.best_validation() < -2.0,
        "validation NLL {}",
        curve.best_validation()
    );
    assert!(curve.best_validation() < curve.validation[0] - 3.0);
    assert_eq!(curve.train.len(), curve.validation.len());
    // Early stopping: either the epoch budget ran out, or exactly `patience` epochs followed the best.
    let epochs = curve.validation.len();
    assert!(
        epochs == config.policy.max_epochs || epochs == curve.best_epoch + config.policy.patience,
        "{epochs} epochs, best {}",
        curve.best_epoch
    );
    assert_eq!(
        curve.best_validation(),
        curve
            .validation
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    );
}

#[test]
fn critic_pretraining_fits_held_out_returns_in_return_units() {
    learner::trainer::torch_setup::set_threads(1);
    let demos = level_episodes(30, 100, 2);
    let mut sac = Sac::new(
        SacConfig {
            hidden_sizes: vec![64, 64],
            seed: 2,
            ..SacConfig::default()
        },
        3,
        1,
        Device::Cpu,
    );
    let config = PretrainConfig::default();
    let report = bc::pretrain_critics(
        &mut sac.critic,
        &mut sac.critic_target,
        &demos,
        &config.critic,
        Device::Cpu,
        &|| true,
    )
    .unwrap();
    println!(
        "critic BC: {} epochs, best {}, returns {:.2} ± {:.2}, held-out R² {:.4}",
        report.curve.validation.len(),
        report.curve.best_epoch,
        report.return_mean,
        report.return_std,
        report.validation_r2
    );
    assert!(report.validation_r2 > 0.9, "R² {}", report.validation_r2);
    assert!(
        report.return_std > 5.0,
        "returns should span tens of units, not be normalised"
    );

    // In return units: a step with c = 0.5 and 50 steps left has G = (0.5 + 0.1 tanh 0.4)(1 − 0.99⁵⁰)/0.01.
    let c = 0.5f32;
    let a = (0.8 * c).tanh();
    let g = (c + 0.1 * a) as f64 * (1.0 - 0.99f64.powi(50)) / 0.01;
    let q = tch::no_grad(|| {
        sac.critic.forward(
            &Tensor::from_slice(&[c, 0.5, 0.0]).view([1, 3]),
            &Tensor::from_slice(&[a]).view([1, 1]),
        )
    });
    for k in 0..2 {
        let qk = q.double_value(&[k, 0]);
        assert!(
            (qk - g).abs() < 0.1 * g.abs() + 1.0,
            "critic {k}: Q = {qk}, G = {g}"
        );
    }
    // The target critics start equal to the pretrained critics.
    assert!(sac
        .critic_target
        .params
        .flat
        .equal(&sac.critic.params.flat.detach()));
}

#[test]
fn pretraining_rejects_demonstrations_of_other_dimensions() {
    let mut sac = Sac::new(
        SacConfig {
            hidden_sizes: vec![8],
            ..SacConfig::default()
        },
        4,
        2,
        Device::Cpu,
    );
    let err = bc::pretrain(
        &mut sac,
        &synthetic_demos(2, 5, 3, 2, 0),
        &PretrainConfig::default(),
        &|| true,
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("obs/act dims 3/2, the agent 4/2"),
        "{err}"
    );
}

#[test]
fn pretraining_stops_before_the_first_epoch_the_caller_refuses() {
    learner::trainer::torch_setup::set_threads(1);
    let demos = synthetic_demos(4, 20, 3, 2, 1);
    let mut sac = Sac::new(
        SacConfig {
            hidden_sizes: vec![8],
            ..SacConfig::default()
        },
        3,
        2,
        Device::Cpu,
    );
    let mut config = PretrainConfig::default();
    config.policy.patience = usize::MAX;
    config.critic.patience = usize::MAX;
    // Three epochs allowed, then a stop is requested (as on SIGTERM between two epochs).
    let asked = std::cell::Cell::new(0);
    let keep_going = || {
        asked.set(asked.get() + 1);
        asked.get() <= 3
    };
    let report = bc::pretrain(&mut sac, &demos, &config, &keep_going).unwrap();
    assert_eq!(report.policy.curve.train.len(), 3);
    assert!((1..=3).contains(&report.policy.curve.best_epoch));
    assert!(
        report.critic.curve.train.is_empty(),
        "the critics never start"
    );
    assert_eq!(
        asked.get(),
        5,
        "asked before each epoch, once more per phase to stop"
    );
}
