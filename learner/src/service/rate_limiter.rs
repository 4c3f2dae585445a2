//! Keeps gradient updates in a fixed ratio to inserted transitions, whatever the number of actors.
//!
//! Single-process SAC (stable-baselines3 with `train_freq = 1`, `gradient_steps = 1`) does one update
//! per environment step once `learning_starts` steps are stored. With many actors, transitions arrive
//! faster or slower than the learner can update; the limiter makes the learner's schedule a function of
//! the insert count alone:
//!
//! * updates allowed so far: `U*(n)`, SAC's own schedule ([`UpdateSchedule::updates_due`]: about
//!   `ratio · (n − learning_starts)`, with `ratio = gradient_steps_per_insert`);
//! * the learner runs an update only while `updates < U*(n)`;
//! * actors get new collection work only while the learner is at most `tolerance_updates` behind
//!   (`U*(n) − updates ≤ tolerance`); otherwise they are told to wait.
//!
//! With `ratio = 1` and one actor this is the single-process schedule: after `n` inserts the learner
//! has done exactly `U*(n)` updates once it has caught up, as SAC stepping its own environment would.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

/// The limiter's own setting (`[rate_limiter]` in the run config); the ratio and the minimum size
/// to sample are SAC's `gradient_steps_per_insert` and `learning_starts`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RateLimiterConfig {
    /// How many updates the learner may lag behind before actors are held back. Default 2000
    /// (about ten training episodes of the paper's farm).
    pub tolerance_updates: u64,
}

impl Default for RateLimiterConfig {
    fn default() -> Self {
        Self {
            tolerance_updates: 2000,
        }
    }
}

/// SAC's update schedule, the two numbers of `[sac]` the limiter follows
/// (`SacConfig::update_schedule`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateSchedule {
    /// Transitions stored before the first update.
    pub learning_starts: u64,
    /// Gradient updates per inserted transition once updates have started.
    pub gradient_steps_per_insert: f64,
}

impl UpdateSchedule {
    /// How many updates in total are due after `inserted` transitions: none before
    /// `learning_starts`, then `gradient_steps_per_insert` per insert from that one on.
    pub fn updates_due(&self, inserted: u64) -> u64 {
        if inserted < self.learning_starts {
            return 0;
        }
        ((inserted - self.learning_starts + 1) as f64 * self.gradient_steps_per_insert).floor()
            as u64
    }
}

/// Insert and update counters with the limiter's rule; shared between the service and the trainer.
#[derive(Debug)]
pub struct RateLimiter {
    schedule: UpdateSchedule,
    tolerance_updates: u64,
    inserted: AtomicU64,
    updates: AtomicU64,
}

impl RateLimiter {
    /// A limiter with no inserts and no updates yet, following `schedule`.
    pub fn new(schedule: UpdateSchedule, config: &RateLimiterConfig) -> Self {
        Self::resumed(schedule, config, 0, 0)
    }

    /// A limiter continuing from saved counters.
    pub fn resumed(
        schedule: UpdateSchedule,
        config: &RateLimiterConfig,
        inserted: u64,
        updates: u64,
    ) -> Self {
        Self {
            schedule,
            tolerance_updates: config.tolerance_updates,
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
        self.schedule.updates_due(self.inserted())
    }

    /// Updates the learner may run now to catch up with the schedule.
    pub fn updates_due(&self) -> u64 {
        self.target_updates().saturating_sub(self.updates())
    }

    /// Whether actors may collect more transitions (the learner is not too far behind).
    pub fn may_collect(&self) -> bool {
        self.updates_due() <= self.tolerance_updates
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limiter(learning_starts: u64, ratio: f64, tolerance_updates: u64) -> RateLimiter {
        let schedule = UpdateSchedule {
            learning_starts,
            gradient_steps_per_insert: ratio,
        };
        RateLimiter::new(schedule, &RateLimiterConfig { tolerance_updates })
    }

    #[test]
    fn ratio_one_reproduces_the_single_process_schedule() {
        let limiter = limiter(100, 1.0, 10);
        let schedule = UpdateSchedule {
            learning_starts: 100,
            gradient_steps_per_insert: 1.0,
        };
        // One transition at a time, updating whenever allowed: SAC stepping its own environment.
        for step in 1..=150u64 {
            limiter.record_inserts(1);
            while limiter.updates_due() > 0 {
                limiter.record_update();
            }
            assert_eq!(limiter.updates(), schedule.updates_due(step));
        }
        assert!(limiter.updates() > 0);
    }

    #[test]
    fn batched_inserts_give_the_same_count_as_single_ones() {
        let batched = limiter(10, 0.5, 1000);
        batched.record_inserts(178);
        let single = limiter(10, 0.5, 1000);
        (0..178).for_each(|_| single.record_inserts(1));
        assert_eq!(batched.target_updates(), single.target_updates());
        assert!(batched.target_updates() > 80);
    }

    #[test]
    fn actors_are_held_back_when_the_learner_lags() {
        let limiter = limiter(0, 1.0, 5);
        limiter.record_inserts(4);
        assert!(limiter.may_collect());
        limiter.record_inserts(2);
        assert!(!limiter.may_collect());
        limiter.record_update();
        limiter.record_update();
        assert!(limiter.may_collect());
    }
}
