//! Phase 4, online SAC: committed training episodes feed the replay buffer, the learner runs the
//! updates the rate limiter allows, broadcasts weights and logs `metrics.csv`; snapshots pause
//! collection at their step counts.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use common::proto::Phase;

use super::{Orchestrator, Phased};
use crate::run::dir::RunDir;
use crate::run::metrics_csv::MetricsRow;
use crate::service::task_board::WorkItem;
use crate::trainer::sac::UpdateMetrics;

/// Updates run between two looks at the snapshot schedule.
const UPDATE_CHUNK: u64 = 32;

/// Time between progress lines.
const PROGRESS_EVERY: Duration = Duration::from_secs(5);

/// Throughput since the last metrics row.
pub(super) struct Rates {
    since: Instant,
    updates: u64,
    env_steps: u64,
}

impl Orchestrator {
    /// Runs online SAC until `schedule.total_env_steps` transitions are committed, with a snapshot
    /// at every step the schedule names.
    pub(super) fn train_online(&mut self) -> Phased<()> {
        let total = self.config.schedule.total_env_steps;
        if self.progress.env_steps >= total {
            return Ok(());
        }
        tracing::info!(total_env_steps = total, "phase: online SAC");
        let mut rates = Rates {
            since: Instant::now(),
            updates: self.sac.updates_done,
            env_steps: self.progress.env_steps,
        };
        let started = (Instant::now(), self.progress.env_steps);
        // Fixed here, not re-derived from the growing step count; each snapshot sets the next.
        self.progress.next_snapshot_step = Some(self.progress.next_snapshot(&self.config.schedule));
        self.open_collection(total);
        loop {
            let updated = self.run_due_updates(UPDATE_CHUNK, &mut rates)?;
            let steps = self.progress.env_steps;
            if steps >= total || steps >= self.progress.next_snapshot(&self.config.schedule) {
                self.finish_in_flight(&mut rates)?;
                if self.progress.env_steps >= total {
                    return Ok(());
                }
                self.snapshot()?;
                self.open_collection(total);
            } else if updated == 0 {
                // Nothing to compute: sleep until the service reports something.
                if let Some(episode) = self.next_episode()? {
                    tracing::warn!(work = ?episode.task.item.work, "unexpected episode during online training; ignored");
                }
            }
            self.progress_line(total, started);
        }
    }

    fn open_collection(&mut self, total: u64) {
        self.state.counters.set_phase(Phase::Training);
        self.collection.open(1, total);
        self.serve_askers();
    }

    /// Stops new training work, waits for the episodes in flight and catches up on updates.
    fn finish_in_flight(&mut self, rates: &mut Rates) -> Phased<()> {
        self.collection.close();
        // Queued episodes no actor has started yet are dropped: collection is over for now.
        self.state.board().withdraw(WorkItem::is_training);
        while self.state.board().outstanding(WorkItem::is_training) > 0 {
            if let Some(episode) = self.next_episode()? {
                tracing::warn!(work = ?episode.task.item.work, "unexpected episode while waiting for training episodes; ignored");
            }
        }
        self.handle_waiting_events()?;
        while self.run_due_updates(u64::MAX, rates)? > 0 {}
        Ok(())
    }

    /// Runs up to `limit` of the updates the rate limiter allows; returns how many ran. Between
    /// two updates it looks for a stop request and handles waiting events, so that neither a stop
    /// nor an actor asking for work waits for a long burst of updates.
    fn run_due_updates(&mut self, limit: u64, rates: &mut Rates) -> Phased<u64> {
        let batch_size = self.config.sac.batch_size;
        let due = self.state.limiter.updates_due().min(limit);
        let mut ran = 0;
        for _ in 0..due {
            self.handle_waiting_events()?;
            let updates = self.sac.updates_done;
            let Some(batch) = self.finetuner.batch(&mut self.replay, batch_size, updates) else {
                break;
            };
            let metrics = self.finetuner.update(&mut self.sac, &batch);
            self.state.limiter.record_update();
            ran += 1;
            let updates = self.sac.updates_done;
            self.state
                .counters
                .updates_done
                .store(updates, Ordering::Relaxed);
            if updates.is_multiple_of(self.config.schedule.broadcast_interval_updates) {
                self.publish_policy();
            }
            if updates.is_multiple_of(self.config.schedule.metrics_interval_updates) {
                self.metrics_row(&metrics, rates)?;
            }
            // The learner caught up a little: actors held back by the limiter may collect again.
            self.serve_askers();
        }
        self.handle_waiting_events()?;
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
