//! Replay ring: wrap-around, uniform seeded sampling, batch validation, demonstration pre-loading.

use common::demos::DemoSet;
use common::transitions::{StepEnd, Transitions};
use learner::bench::synthetic_replay;
use learner::trainer::replay::{ReplayBuffer, ReplayConfig};

/// `n` transitions on obs 2 / act 1 whose every value encodes the transition id `first + i`.
fn numbered(first: usize, n: usize) -> Transitions {
    let ids: Vec<f32> = (first..first + n).map(|i| i as f32).collect();
    Transitions {
        obs_dim: 2,
        act_dim: 1,
        obs: ids.iter().flat_map(|&i| [i, -i]).collect(),
        actions: ids.clone(),
        rewards: ids.iter().map(|i| i * 10.0).collect(),
        next_obs: ids.iter().flat_map(|&i| [i + 0.5, -i]).collect(),
        terminal: vec![0.0; n],
        truncated: ids
            .iter()
            .map(|i| f32::from((*i as usize).is_multiple_of(3)))
            .collect(),
    }
}

/// Concatenates sampled batches (a batch never exceeds the stored rows).
fn concat(batches: impl Iterator<Item = Transitions>) -> Transitions {
    let mut all = Transitions::new(2, 1);
    for b in batches {
        all.append(&b).unwrap();
    }
    all
}

fn buffer(capacity: usize, seed: u64) -> ReplayBuffer {
    ReplayBuffer::new(
        ReplayConfig {
            capacity,
            seed,
            ..ReplayConfig::default()
        },
        2,
        1,
    )
}

#[test]
fn ring_wraps_and_keeps_the_newest_rows_consistently() {
    let mut replay = buffer(5, 0);
    assert!(replay.sample(1).is_none(), "empty buffer gives no batch");
    replay.insert(&numbered(0, 3)).unwrap();
    assert!(replay.sample(4).is_none(), "fewer rows than the batch");
    replay.insert(&numbered(3, 4)).unwrap();
    assert_eq!((replay.len(), replay.inserted()), (5, 7));
    let batch = concat((0..80).map(|_| replay.sample(5).unwrap()));
    let mut seen = std::collections::BTreeSet::new();
    for row in 0..400 {
        let id = batch.actions[row];
        seen.insert(id as usize);
        // Every column of a sampled row belongs to the same transition.
        assert_eq!(batch.obs[2 * row..2 * row + 2], [id, -id]);
        assert_eq!(batch.next_obs[2 * row], id + 0.5);
        assert_eq!(batch.rewards[row], id * 10.0);
        assert_eq!(
            batch.truncated[row],
            f32::from((id as usize).is_multiple_of(3))
        );
    }
    // Ids 0 and 1 were overwritten; 2..=6 remain and all get sampled.
    assert_eq!(seen.into_iter().collect::<Vec<_>>(), [2, 3, 4, 5, 6]);
}

#[test]
fn sampling_is_uniform_and_reproducible_from_the_seed() {
    let mut a = buffer(10, 7);
    let mut b = buffer(10, 7);
    let mut c = buffer(10, 8);
    for r in [&mut a, &mut b, &mut c] {
        r.insert(&numbered(0, 10)).unwrap();
    }
    let (sa, sb, sc) = (
        a.sample(10).unwrap(),
        b.sample(10).unwrap(),
        c.sample(10).unwrap(),
    );
    assert_eq!(sa, sb);
    assert_ne!(sa.actions, sc.actions);
    let mut counts = [0usize; 10];
    for _ in 0..1000 {
        for id in a.sample(10).unwrap().actions {
            counts[id as usize] += 1;
        }
    }
    // 10,000 draws over 10 rows: each count is 1000 ± 30 (1σ); allow 5σ.
    assert!(
        counts.iter().all(|&n| (850..=1150).contains(&n)),
        "{counts:?}"
    );
}

#[test]
fn bad_batches_are_rejected_without_changing_the_buffer() {
    let mut replay = buffer(4, 0);
    let mut short = numbered(0, 2);
    short.next_obs.pop();
    let err = replay.insert(&short).unwrap_err().to_string();
    assert!(
        err.contains("next_obs has 3 values, expected 4 for 2 rows"),
        "{err}"
    );
    let mut nan = numbered(0, 2);
    nan.rewards[1] = f32::NAN;
    assert!(replay
        .insert(&nan)
        .unwrap_err()
        .to_string()
        .contains("rewards row 1 is not finite"));
    assert_eq!(replay.len(), 0);
    // 4 rows × (2 + 1 + 1 + 2 + 1 + 1) f32.
    assert_eq!(replay.memory_bytes(), 4 * 8 * 4);
    assert!(replay.memory_report().contains("4 rows x 8 f32"));
    assert_eq!(ReplayConfig::default().capacity, 1_000_000);
    assert!(!ReplayConfig::default().preload_demos);
}

#[test]
fn preloaded_demonstrations_mark_terminal_and_truncated_ends() {
    let mut ended = Transitions::new(2, 1);
    ended.push(&[1.0, 1.0], &[0.1], 1.0, &[2.0, 2.0], StepEnd::Continues);
    ended.push(&[2.0, 2.0], &[0.2], 2.0, &[3.0, 3.0], StepEnd::Continues);
    ended.close_episode();
    let mut timed_out = Transitions::new(2, 1);
    timed_out.push(&[5.0, 5.0], &[0.5], 5.0, &[6.0, 6.0], StepEnd::Truncated);
    timed_out.close_episode();
    let demos = DemoSet {
        obs_dim: 2,
        act_dim: 1,
        episodes: vec![ended, timed_out],
    };
    let mut replay = buffer(8, 0);
    replay.preload(&demos).unwrap();
    assert_eq!(replay.len(), 3);
    let batch = concat((0..100).map(|_| replay.sample(2).unwrap()));
    for row in 0..200 {
        let (reward, terminal, truncated) = (
            batch.rewards[row],
            batch.terminal[row],
            batch.truncated[row],
        );
        let expected = match reward as i32 {
            1 => (0.0, 0.0),
            2 => (1.0, 0.0), // last step without truncation: a terminal state
            5 => (0.0, 1.0), // time limit: bootstraps, not terminal
            other => panic!("unexpected reward {other}"),
        };
        assert_eq!((terminal, truncated), expected, "reward {reward}");
    }
}

/// FNV-1a over the bits of every value of every column of 20 batches of 256 from a seeded buffer.
fn sampled_digest() -> u64 {
    let mut replay = synthetic_replay(24, 4, 500, 3);
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for _ in 0..20 {
        let batch = replay.sample(256).expect("500 rows stored");
        for column in batch.columns() {
            for byte in column.iter().flat_map(|v| v.to_bits().to_le_bytes()) {
                hash = (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    hash
}

#[test]
fn sampled_rows_are_pinned_bit_for_bit() {
    // The digest the replay buffer gave before its columns became `common::transitions`; a change
    // to filling, storing or sampling the ring that alters any sampled bit changes it.
    assert_eq!(sampled_digest(), 0x5b8b_b425_7251_4c62);
}
