//! Progress counters of a run, shared between the service and the orchestrator.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use common::proto::{Phase, StatusReply};

/// Lock-free counters that every part of the learner updates and `Status` reads.
#[derive(Debug)]
pub struct RunCounters {
    started: Instant,
    phase: AtomicU64,
    /// Actors currently registered.
    pub actors_registered: AtomicU64,
    /// Transitions accepted into the replay buffer.
    pub transitions_received: AtomicU64,
    /// Gradient updates performed.
    pub updates_done: AtomicU64,
    /// Episodes reported by actors.
    pub episodes_completed: AtomicU64,
    /// Tasks re-issued after their lease expired.
    pub tasks_reissued: AtomicU64,
    /// Batches refused as malformed or out of place.
    pub batches_rejected: AtomicU64,
    /// Policy staleness over committed training transitions (all agents).
    staleness: Staleness,
    /// Transitions held by the replay buffer.
    pub replay_size: AtomicU64,
    /// Every controller's mean gain in the newest complete round that evaluated it (metrics).
    latest_gains: Mutex<BTreeMap<String, LatestGain>>,
}

/// Policy staleness (learner version at commit minus the version that acted) summed over
/// committed training transitions, lock-free.
#[derive(Debug, Default)]
pub struct Staleness {
    sum: AtomicU64,
    count: AtomicU64,
}

impl Staleness {
    /// Records `transitions` transitions chosen by a policy `staleness` versions old.
    pub fn record(&self, staleness: u64, transitions: u64) {
        self.sum
            .fetch_add(staleness * transitions, Ordering::Relaxed);
        self.count.fetch_add(transitions, Ordering::Relaxed);
    }

    /// The mean over the recorded transitions (0 when none).
    pub fn mean(&self) -> f64 {
        let count = self.count.load(Ordering::Relaxed);
        if count == 0 {
            0.0
        } else {
            self.sum.load(Ordering::Relaxed) as f64 / count as f64
        }
    }
}

/// A controller's mean gain in the newest complete evaluation round that evaluated it (the
/// reference controllers are evaluated in a run's first round only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatestGain {
    /// The round's snapshot step.
    pub snapshot_step: u64,
    /// Mean gain % over the zero-yaw farm.
    pub gain_pct: f64,
}

impl RunCounters {
    /// Fresh counters, all zero, in the idle phase; uptime counts from now.
    pub fn new() -> Arc<Self> {
        Arc::new(Self {
            started: Instant::now(),
            phase: AtomicU64::new(Phase::Idle as u64),
            actors_registered: AtomicU64::new(0),
            transitions_received: AtomicU64::new(0),
            updates_done: AtomicU64::new(0),
            episodes_completed: AtomicU64::new(0),
            tasks_reissued: AtomicU64::new(0),
            batches_rejected: AtomicU64::new(0),
            staleness: Staleness::default(),
            replay_size: AtomicU64::new(0),
            latest_gains: Mutex::new(BTreeMap::new()),
        })
    }

    /// Moves the run to another phase.
    pub fn set_phase(&self, phase: Phase) {
        self.phase.store(phase as u64, Ordering::Relaxed);
    }

    /// Records that `transitions` training transitions were chosen by a policy `staleness`
    /// versions older than the learner's at commit time.
    pub fn record_staleness(&self, staleness: u64, transitions: u64) {
        self.staleness.record(staleness, transitions);
    }

    /// Mean staleness over committed training transitions (0 when none).
    pub fn mean_staleness(&self) -> f64 {
        self.staleness.mean()
    }

    /// Records the mean gains of a complete evaluation round at `snapshot_step`, one per
    /// controller it evaluated.
    pub fn record_evaluation(
        &self,
        snapshot_step: u64,
        gains: impl IntoIterator<Item = (String, f64)>,
    ) {
        let mut latest = self.latest_gains.lock().unwrap_or_else(|e| e.into_inner());
        for (controller, gain_pct) in gains {
            latest.insert(
                controller,
                LatestGain {
                    snapshot_step,
                    gain_pct,
                },
            );
        }
    }

    /// Every controller evaluated so far in this process, with its newest round's mean gain.
    pub fn latest_gains(&self) -> BTreeMap<String, LatestGain> {
        self.latest_gains
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// A consistent-enough snapshot for the `Status` RPC.
    pub fn status(&self) -> StatusReply {
        let read = |c: &AtomicU64| c.load(Ordering::Relaxed);
        StatusReply {
            version: env!("CARGO_PKG_VERSION").to_string(),
            uptime_s: self.started.elapsed().as_secs_f64(),
            phase: read(&self.phase) as i32,
            actors_registered: read(&self.actors_registered),
            transitions_received: read(&self.transitions_received),
            updates_done: read(&self.updates_done),
            // The broadcast (`WeightsBroadcast`) owns the version; the service fills it in.
            policy_version: 0,
            // The rate limiters own the insert counts; the service fills them in.
            env_steps: 0,
            // The service knows its agents and fills this in.
            agents: 0,
            episodes_completed: read(&self.episodes_completed),
            tasks_reissued: read(&self.tasks_reissued),
            batches_rejected: read(&self.batches_rejected),
            mean_staleness: self.mean_staleness(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_reflects_counters_and_phase() {
        let counters = RunCounters::new();
        counters
            .transitions_received
            .fetch_add(7, Ordering::Relaxed);
        counters.set_phase(Phase::Training);
        let status = counters.status();
        assert_eq!(status.transitions_received, 7);
        assert_eq!(status.phase, Phase::Training as i32);
        assert_eq!(status.version, env!("CARGO_PKG_VERSION"));
        assert!(status.uptime_s >= 0.0);
    }
}
