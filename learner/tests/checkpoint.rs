//! Resume test: N updates, save, load, N more updates equals 2N updates straight, bit for bit (CPU).

use learner::bench::synthetic_replay;
use learner::trainer::checkpoint;
use learner::trainer::replay::ReplayBuffer;
use learner::trainer::sac::{Sac, SacConfig, UpdateMetrics};
use tch::{Device, Tensor};

const N: usize = 15;

fn run(sac: &mut Sac, replay: &mut ReplayBuffer, updates: usize) -> Vec<UpdateMetrics> {
    (0..updates)
        .map(|_| sac.update(&replay.sample(sac.config.batch_size).unwrap()))
        .collect()
}

/// Every tensor of the learner's state, for exact comparison.
fn state(sac: &Sac) -> Vec<Tensor> {
    let mut out = vec![
        sac.policy.params.flat.detach().copy(),
        sac.critic.params.flat.detach().copy(),
        sac.critic_target.params.flat.detach().copy(),
        sac.log_alpha.detach().copy(),
    ];
    for opt in [&sac.policy_opt, &sac.critic_opt, &sac.alpha_opt] {
        out.push(opt.m.copy());
        out.push(opt.v.copy());
    }
    out
}

/// N updates of an agent of `config`, a checkpoint, N more: equal to 2N straight, bit for bit;
/// returns the folder holding the checkpoint.
fn assert_resume_is_exact(config: SacConfig) -> tempfile::TempDir {
    learner::trainer::torch_setup::set_threads(1);
    let mut straight = Sac::new(config.clone(), 24, 4, Device::Cpu);
    let mut straight_replay = synthetic_replay(24, 4, 500, 3);
    run(&mut straight, &mut straight_replay, N);

    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path();
    checkpoint::save(dir, &straight, Some(&straight_replay)).unwrap();
    let tail_straight = run(&mut straight, &mut straight_replay, N);

    let (mut resumed, replay) = checkpoint::load(dir, Device::Cpu).unwrap();
    let mut resumed_replay = replay.expect("replay buffer was saved");
    assert_eq!(resumed.updates_done, N as u64);
    let tail_resumed = run(&mut resumed, &mut resumed_replay, N);

    assert_eq!(tail_straight, tail_resumed, "metrics of the last N updates");
    assert_eq!(resumed.updates_done, 2 * N as u64);
    for (k, (a, b)) in state(&straight).iter().zip(state(&resumed)).enumerate() {
        assert!(a.equal(&b), "state tensor #{k} differs after resuming");
    }
    assert_eq!(
        (resumed.policy_opt.steps, resumed.alpha_opt.steps),
        (2 * N as u64, 2 * N as u64)
    );
    dir_tmp
}

fn small_config() -> SacConfig {
    SacConfig {
        batch_size: 64,
        hidden_sizes: vec![64, 64],
        seed: 11,
        ..SacConfig::default()
    }
}

#[test]
fn layer_normalised_critics_resume_bit_identically_too() {
    let dir = assert_resume_is_exact(SacConfig {
        critic_layer_norm: true,
        ..small_config()
    });
    let (sac, _) = checkpoint::load(dir.path(), Device::Cpu).unwrap();
    assert!(
        sac.config.critic_layer_norm,
        "the manifest keeps the setting"
    );
    let names: Vec<String> = sac
        .critic
        .params
        .named()
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert!(
        names.contains(&"layer.1.norm.gain".to_string()),
        "{names:?}"
    );
}

#[test]
fn resumed_learner_continues_bit_identically() {
    let dir_tmp = assert_resume_is_exact(small_config());
    let dir = dir_tmp.path();
    // A damaged checkpoint is a clear error naming the fault.
    let manifest = dir.join("manifest.toml");
    let text = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(
        &manifest,
        text.replace(
            &format!("format_version = {}", checkpoint::CHECKPOINT_FORMAT_VERSION),
            "format_version = 9",
        ),
    )
    .unwrap();
    let err = format!("{:#}", checkpoint::load(dir, Device::Cpu).unwrap_err());
    assert!(err.contains("format_version 9"), "{err}");
}
