//! The actors' nalgebra forward pass (`common::policy`) reproduces the tch policy network it was
//! exported from.

use common::policy::MlpPolicy;
use learner::bench::synthetic_replay;
use learner::trainer::sac::{Sac, SacConfig};
use rand::{Rng, SeedableRng};
use tch::{Device, Kind, Tensor};

#[test]
fn exported_policy_matches_the_tch_policy_network_on_1000_observations() {
    learner::trainer::torch_setup::set_threads(1);
    let mut sac = Sac::new(
        SacConfig {
            batch_size: 32,
            learning_rate: 3e-3,
            seed: 5,
            ..SacConfig::default()
        },
        24,
        4,
        Device::Cpu,
    );
    // A few updates so that the weights are not just their initial distribution.
    let mut replay = synthetic_replay(24, 4, 256, 9);
    for _ in 0..5 {
        sac.update(&replay.sample(32).unwrap());
    }
    let path_dir = tempfile::tempdir().unwrap();
    let path = path_dir.path().join("parity.policy");
    sac.export_policy(&path).unwrap();
    let mut policy = MlpPolicy::load(&path).unwrap();
    assert_eq!((policy.obs_dim(), policy.act_dim()), (24, 4));

    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let obs: Vec<f32> = (0..1000 * 24).map(|_| rng.gen_range(-3.0..3.0)).collect();
    let (mean, log_std) = tch::no_grad(|| {
        sac.policy
            .forward(&Tensor::from_slice(&obs).view([1000, 24]))
    });
    let tch_action = Vec::<f32>::try_from(&mean.tanh().view([-1])).unwrap();
    let tch_log_std = Vec::<f32>::try_from(&log_std.to_kind(Kind::Float).view([-1])).unwrap();
    let mut worst = 0.0f32;
    for (i, s) in obs.chunks(24).enumerate() {
        let action = policy.act_deterministic(s).to_vec();
        for (d, a) in action.iter().enumerate() {
            worst = worst.max((a - tch_action[4 * i + d]).abs());
        }
        let (_, ls) = policy.distribution(s);
        for (d, l) in ls.iter().enumerate() {
            assert!(
                (l - tch_log_std[4 * i + d]).abs() < 1e-4,
                "log σ of obs {i}, dim {d}"
            );
        }
    }
    assert!(worst < 1e-5, "largest action difference {worst}");
    // Its speed is a benchmark's business (`cargo bench -p learner --bench sac`,
    // policy_inference_nalgebra_24_256_256_4), not this test's.
}
