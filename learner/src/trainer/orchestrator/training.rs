//! Phase 4, online SAC: committed training episodes feed the replay buffer, the learner runs the
//! updates the rate limiter allows, broadcasts weights and logs `metrics.csv`; snapshots pause
//! collection at their step counts.

use std::sync::atomic::Ordering;
use std::time::Instant;

use common::proto::Phase;

use super::{Orchestrator, IDLE_WAIT, PROGRESS_EVERY};
use crate::run::dir::RunDir;
use crate::run::metrics_csv::MetricsRow;
use crate::service::task_board::WorkKind;
use crate::trainer::sac::UpdateMetrics;

/// Updates run between two looks at the inbox.
const UPDATE_CHUNK: u64 = 32;

/// Throughput since the last metrics row.
struct Rates {
    since: Instant,
    updates: u64,
    env_steps: u64,
}

impl Orchestrator {
    /// Runs online SAC until `schedule.total_env_steps` transitions are committed, with a snapshot
    /// at every `schedule.snapshot_interval_steps`.
    pub(super) fn train_online(&mut self) -> anyhow::Result<()> {
        let total = self.config.schedule.total_env_steps;
        let interval = self.config.schedule.snapshot_interval_steps;
        if self.progress.env_steps >= total {
            return Ok(());
        }
        tracing::info!(total_env_steps = total, "phase: online SAC");
        let mut next_snapshot = self.progress.next_snapshot(interval);
        let mut rates = Rates {
            since: Instant::now(),
            updates: self.sac.updates_done,
            env_steps: self.progress.env_steps,
        };
        let started = (Instant::now(), self.progress.env_steps);
        self.open_collection(total);
        loop {
            let received = self.take_committed();
            let updated = self.run_due_updates(UPDATE_CHUNK, &mut rates)?;
            let done = self.progress.env_steps >= total;
            if done || self.progress.env_steps >= next_snapshot {
                self.finish_in_flight(&mut rates)?;
                if self.progress.env_steps >= total {
                    return Ok(());
                }
                self.snapshot()?;
                next_snapshot = self.progress.next_snapshot(interval);
                self.open_collection(total);
            }
            if received == 0 && updated == 0 {
                std::thread::sleep(IDLE_WAIT);
            }
            self.progress_line(total, started);
        }
    }

    fn open_collection(&mut self, total: u64) {
        self.state.counters.set_phase(Phase::Training);
        self.state
            .training
            .open(1, total, self.progress.training_episodes);
    }

    /// Stops new training work, waits for the episodes in flight and catches up on updates.
    fn finish_in_flight(&mut self, rates: &mut Rates) -> anyhow::Result<()> {
        self.state.training.close();
        self.progress.training_episodes = self.state.training.episodes_generated();
        let is_training = |kind: &WorkKind| matches!(kind, WorkKind::Training { .. });
        while self.state.board().outstanding(|i| is_training(&i.kind)) > 0 {
            if let Some(episode) = self.next_episode(IDLE_WAIT) {
                self.accept_training(episode);
            }
        }
        self.take_committed();
        while self.run_due_updates(u64::MAX, rates)? > 0 {}
        Ok(())
    }

    /// Moves every committed episode from the inbox into the replay buffer; returns how many.
    fn take_committed(&mut self) -> usize {
        let mut n = 0;
        while let Ok(episode) = self.inbox.try_recv() {
            self.accept_training(episode);
            n += 1;
        }
        n
    }

    /// Runs up to `limit` of the updates the rate limiter allows; returns how many ran.
    fn run_due_updates(&mut self, limit: u64, rates: &mut Rates) -> anyhow::Result<u64> {
        let batch_size = self.config.sac.batch_size;
        let due = self.state.limiter.updates_due().min(limit);
        let mut ran = 0;
        for _ in 0..due {
            let Some(batch) = self.replay.sample(batch_size) else {
                break;
            };
            let metrics = self.sac.update(&batch);
            self.state.limiter.record_update();
            ran += 1;
            let updates = self.sac.updates_done;
            self.state
                .counters
                .updates_done
                .store(updates, Ordering::Relaxed);
            if updates.is_multiple_of(self.config.schedule.broadcast_interval_updates) {
                self.publish_policy()?;
            }
            if updates.is_multiple_of(self.config.schedule.metrics_interval_updates) {
                self.metrics_row(&metrics, rates)?;
            }
        }
        Ok(ran)
    }

    fn metrics_row(&mut self, m: &UpdateMetrics, rates: &mut Rates) -> anyhow::Result<()> {
        let elapsed = rates.since.elapsed().as_secs_f64().max(1e-9);
        let updates = self.sac.updates_done;
        let env_steps = self.progress.env_steps;
        let mean_reward = if self.recent_rewards.is_empty() {
            f64::NAN
        } else {
            self.recent_rewards.iter().sum::<f64>() / self.recent_rewards.len() as f64
        };
        self.metrics_log.row(&MetricsRow {
            updates,
            env_steps,
            losses_critic: m.critic_loss,
            losses_policy: m.policy_loss,
            charts_alpha: m.alpha,
            charts_q_mean: m.q_mean,
            charts_mean_episode_reward: mean_reward,
            charts_mean_staleness: self.state.counters.mean_staleness(),
            updates_per_s: (updates - rates.updates) as f64 / elapsed,
            env_steps_per_s: (env_steps - rates.env_steps) as f64 / elapsed,
        })?;
        *rates = Rates {
            since: Instant::now(),
            updates,
            env_steps,
        };
        Ok(())
    }

    fn progress_line(&mut self, total: u64, (t0, steps0): (Instant, u64)) {
        if self.last_progress_line.elapsed() < PROGRESS_EVERY {
            return;
        }
        self.last_progress_line = Instant::now();
        let steps = self.progress.env_steps;
        let rate = (steps - steps0) as f64 / t0.elapsed().as_secs_f64().max(1e-9);
        let eta_s = if rate > 0.0 {
            (total.saturating_sub(steps)) as f64 / rate
        } else {
            f64::INFINITY
        };
        tracing::info!(
            "training: {steps}/{total} env steps ({:.0} %), {} updates, {rate:.0} env steps/s, alpha {:.3}, staleness {:.2}, ETA {eta_s:.0} s",
            100.0 * steps as f64 / total as f64,
            self.sac.updates_done,
            self.sac.alpha(),
            self.state.counters.mean_staleness(),
        );
    }
}

/// Draws `learning_curve.png`: mean evaluation gain of the policy per snapshot, with each
/// reference controller's mean as a horizontal line.
pub fn plot_learning_curve(run: &RunDir) -> anyhow::Result<()> {
    crate::run::plots::learning_curve(&run.csv("eval.csv"), &run.learning_curve())
}
