//! Keeps gradient updates in a fixed ratio to inserted transitions, whatever the number of actors.
//!
//! Single-process SAC (stable-baselines3 with `train_freq = 1`, `gradient_steps = 1`) does one update
//! per environment step once `learning_starts` steps are stored. With many actors, transitions arrive
//! faster or slower than the learner can update; the limiter makes the learner's schedule a function of
//! the insert count alone:
//!
//! * updates allowed so far: `U*(n) = ⌊ratio · (n − min_size_to_sample)⌋` for `n ≥ min_size_to_sample`;
//! * the learner runs an update only while `updates < U*(n)`;
//! * actors get new collection work only while the learner is at most `tolerance_updates` behind
//!   (`U*(n) − updates ≤ tolerance`); otherwise they are told to wait.
//!
//! With `ratio = 1` and one actor this is the single-process schedule: after `n` inserts the learner
//! has done exactly `n − min_size_to_sample` updates once it has caught up.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

/// The limiter's settings (`[rate_limiter]` in the run config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RateLimiterConfig {
    /// Gradient updates per inserted transition. Default 1.0 (single-process SAC).
    pub updates_per_insert: f64,
    /// Transitions stored before the first update (SAC's `learning_starts`). Default 100.
    pub min_size_to_sample: u64,
    /// How many updates the learner may lag behind before actors are held back. Default 2000
    /// (about ten training episodes of the paper's farm).
    pub tolerance_updates: u64,
}

impl Default for RateLimiterConfig {
    fn default() -> Self {
        Self {
            updates_per_insert: 1.0,
            min_size_to_sample: 100,
            tolerance_updates: 2000,
        }
    }
}

/// Insert and update counters with the limiter's rule; shared between the service and the trainer.
#[derive(Debug, Default)]
pub struct RateLimiter {
    config: RateLimiterConfig,
    inserted: AtomicU64,
    updates: AtomicU64,
}

impl RateLimiter {
    /// A limiter with no inserts and no updates yet.
    pub fn new(config: RateLimiterConfig) -> Self {
        Self::resumed(config, 0, 0)
    }

    /// A limiter continuing from saved counters.
    pub fn resumed(config: RateLimiterConfig, inserted: u64, updates: u64) -> Self {
        Self {
            config,
            inserted: AtomicU64::new(inserted),
            updates: AtomicU64::new(updates),
        }
    }

    /// Records `n` inserted transitions.
    pub fn record_inserts(&self, n: u64) {
        self.inserted.fetch_add(n, Ordering::Relaxed);
    }

    /// Records one gradient update.
    pub fn record_update(&self) {
        self.updates.fetch_add(1, Ordering::Relaxed);
    }

    /// Transitions inserted so far.
    pub fn inserted(&self) -> u64 {
        self.inserted.load(Ordering::Relaxed)
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates.load(Ordering::Relaxed)
    }

    /// `U*(n)`: updates the schedule allows after the inserts so far.
    pub fn target_updates(&self) -> u64 {
        let inserted = self.inserted();
        if inserted < self.config.min_size_to_sample {
            return 0;
        }
        ((inserted - self.config.min_size_to_sample) as f64 * self.config.updates_per_insert)
            .floor() as u64
    }

    /// Updates the learner may run now to catch up with the schedule.
    pub fn updates_due(&self) -> u64 {
        self.target_updates().saturating_sub(self.updates())
    }

    /// Whether actors may collect more transitions (the learner is not too far behind).
    pub fn may_collect(&self) -> bool {
        self.updates_due() <= self.config.tolerance_updates
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratio_one_reproduces_the_single_process_schedule() {
        let limiter = RateLimiter::new(RateLimiterConfig {
            updates_per_insert: 1.0,
            min_size_to_sample: 100,
            tolerance_updates: 10,
        });
        // One transition at a time, updating whenever allowed: exactly SB3's train_freq = 1.
        let mut updates_after_step = Vec::new();
        for _ in 0..150 {
            limiter.record_inserts(1);
            while limiter.updates_due() > 0 {
                limiter.record_update();
            }
            updates_after_step.push(limiter.updates());
        }
        assert_eq!(updates_after_step[98], 0);
        assert_eq!(updates_after_step[99], 0);
        assert_eq!(updates_after_step[100], 1);
        assert_eq!(updates_after_step[149], 50);
    }

    #[test]
    fn batched_inserts_give_the_same_count_as_single_ones() {
        let config = RateLimiterConfig {
            updates_per_insert: 0.5,
            min_size_to_sample: 10,
            tolerance_updates: 1000,
        };
        let limiter = RateLimiter::new(config);
        limiter.record_inserts(178);
        assert_eq!(limiter.target_updates(), 84);
    }

    #[test]
    fn actors_are_held_back_when_the_learner_lags() {
        let limiter = RateLimiter::new(RateLimiterConfig {
            updates_per_insert: 1.0,
            min_size_to_sample: 0,
            tolerance_updates: 5,
        });
        limiter.record_inserts(5);
        assert!(limiter.may_collect());
        limiter.record_inserts(1);
        assert!(!limiter.may_collect());
        limiter.record_update();
        assert!(limiter.may_collect());
    }
}
