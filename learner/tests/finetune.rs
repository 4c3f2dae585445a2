//! The fine-tuning options (`learner::trainer::finetune`): each does what it says, and with all of
//! them off the SAC update is bit for bit the paper's.

use learner::bench::synthetic_replay;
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

#[test]
fn default_updates_are_pinned_bit_for_bit() {
    // The digest the update gave before the fine-tuning options existed: with every option off,
    // an update is the paper's (stable-baselines3's order) to the last bit.
    assert_eq!(default_update_digest(), 0x25c9_5507_7fb2_8b26);
}
