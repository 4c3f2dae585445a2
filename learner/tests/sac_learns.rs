//! SAC really learns: a 2-D point reaching a random goal, trained from scratch on one CPU thread.
//!
//! Task: position `p` and goal `g` uniform in `[-1, 1]²`, observation `[p, g]`, action `a ∈ [-1, 1]²`
//! moves `p ← p + 0.1 a`; reward `−|p − g|`; episodes end by time limit (truncation, bootstrapped)
//! after 40 steps. A random policy ends about 1 away from the goal. Budget: 4,000 environment steps,
//! one update per step once learning starts at 500 (3,501 updates of batch 128 on 64–64 networks);
//! it reached a mean final distance of 0.04–0.05 for seeds 3, 7 and 21. How fast the updates run is
//! the benchmarks' business (`cargo bench -p learner --bench sac`), not this test's.

use common::transitions::{StepEnd, Transitions};
use learner::trainer::replay::{ReplayBuffer, ReplayConfig};
use learner::trainer::sac::{Sac, SacConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::Device;

const EPISODE_STEPS: usize = 40;
const STEP_SIZE: f32 = 0.1;

struct PointReach {
    pos: [f32; 2],
    goal: [f32; 2],
    t: usize,
}

impl PointReach {
    fn reset(rng: &mut ChaCha8Rng) -> Self {
        let mut point = || [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)];
        Self {
            pos: point(),
            goal: point(),
            t: 0,
        }
    }

    fn obs(&self) -> [f32; 4] {
        [self.pos[0], self.pos[1], self.goal[0], self.goal[1]]
    }

    fn distance(&self) -> f32 {
        ((self.pos[0] - self.goal[0]).powi(2) + (self.pos[1] - self.goal[1]).powi(2)).sqrt()
    }

    /// Applies `action`; returns the reward and whether the time limit is reached.
    fn step(&mut self, action: &[f32]) -> (f32, bool) {
        for (p, a) in self.pos.iter_mut().zip(action) {
            *p += STEP_SIZE * a.clamp(-1.0, 1.0);
        }
        self.t += 1;
        (-self.distance(), self.t == EPISODE_STEPS)
    }
}

/// Mean final distance of the deterministic policy over `episodes` fresh episodes.
fn evaluate(sac: &mut Sac, episodes: usize, seed: u64) -> f32 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut total = 0.0;
    for _ in 0..episodes {
        let mut env = PointReach::reset(&mut rng);
        loop {
            let action = sac.act(&env.obs(), true);
            if env.step(&action).1 {
                break;
            }
        }
        total += env.distance();
    }
    total / episodes as f32
}

#[test]
fn sac_learns_to_reach_a_random_goal() {
    learner::trainer::torch_setup::set_threads(1);
    let config = SacConfig {
        hidden_sizes: vec![64, 64],
        batch_size: 128,
        learning_starts: 500,
        seed: 3,
        ..SacConfig::default()
    };
    let mut sac = Sac::new(config.clone(), 4, 2, Device::Cpu);
    let mut replay = ReplayBuffer::new(
        ReplayConfig {
            capacity: 10_000,
            seed: 4,
            ..ReplayConfig::default()
        },
        4,
        2,
    );
    let before = evaluate(&mut sac, 20, 99);

    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut env = PointReach::reset(&mut rng);
    let total_steps = 4_000u64;
    for step in 1..=total_steps {
        let obs = env.obs();
        let action = if step <= config.learning_starts {
            vec![rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)]
        } else {
            sac.act(&obs, false)
        };
        let (reward, truncated) = env.step(&action);
        let mut transition = Transitions::new(obs.len(), action.len());
        transition.push(
            &obs,
            &action,
            reward,
            &env.obs(),
            StepEnd::time_limit(truncated),
        );
        replay.insert(&transition).unwrap();
        while sac.updates_done < config.update_schedule().updates_due(replay.inserted()) {
            let batch = replay
                .sample(config.batch_size)
                .expect("learning starts after a full batch");
            sac.update(&batch);
        }
        if truncated {
            env = PointReach::reset(&mut rng);
        }
    }
    let after = evaluate(&mut sac, 20, 99);
    println!(
        "point reach: mean final distance {before:.3} -> {after:.3} after {} updates",
        sac.updates_done
    );
    assert_eq!(sac.updates_done, total_steps - config.learning_starts + 1);
    assert!(
        before > 0.5,
        "the untrained policy should not already solve the task ({before})"
    );
    assert!(
        after < 0.1,
        "mean final distance {after} after {} updates",
        sac.updates_done
    );
}
