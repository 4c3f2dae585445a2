//! Phase 4, online SAC: committed training episodes feed their agent's replay buffer, the learner
//! runs the updates the rate limiters allow, broadcasts weights and logs each agent's
//! `metrics.csv`; snapshots pause collection at their step counts.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use common::proto::Phase;

use super::{Feed, Orchestrator, Phased};
use crate::records::dir::RunDir;
use crate::records::metrics_csv::MetricsRow;
use crate::service::task_board::WorkItem;
use common::transitions::Transitions;

use crate::trainer::finetune::FineTuner;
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

impl Rates {
    fn new(updates: u64, env_steps: u64) -> Self {
        Self {
            since: Instant::now(),
            updates,
            env_steps,
        }
    }
}

impl Orchestrator {
    /// Runs online SAC until every agent has `schedule.total_env_steps` transitions committed,
    /// with a snapshot at every step the schedule names.
    pub(super) fn train_online(&mut self) -> Phased<()> {
        let total = self.agents[0].config.schedule.total_env_steps;
        if self.agents.iter().all(|a| a.progress.env_steps >= total) {
            return Ok(());
        }
        tracing::info!(
            total_env_steps = total,
            agents = self.agents.len(),
            deterministic = self.is_scheduled(),
            "phase: online SAC"
        );
        let updates = self.sac.updates_done;
        let mut rates: Vec<Rates> = self
            .agents
            .iter()
            .map(|a| Rates::new(updates, a.progress.env_steps))
            .collect();
        let started = (Instant::now(), self.env_steps());
        // Fixed here, not re-derived from the growing step count; each snapshot sets the next.
        // One step for the whole population: the earliest any agent has due.
        let next = self
            .agents
            .iter()
            .map(|a| a.progress.next_snapshot(&a.config.schedule))
            .min()
            .expect("at least one agent");
        for agent in &mut self.agents {
            agent.progress.next_snapshot_step = Some(next);
        }
        if self.is_scheduled() {
            return self.train_scheduled(total, &mut rates, started);
        }
        self.open_collection(total);
        loop {
            let updated = self.run_due_updates(UPDATE_CHUNK, &mut rates)?;
            if self.segment_done(total) {
                self.finish_in_flight(&mut rates)?;
                if self.agents.iter().all(|a| a.progress.env_steps >= total) {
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

    /// Whether training follows the deterministic schedule.
    pub(super) fn is_scheduled(&self) -> bool {
        matches!(self.feed, Feed::Scheduled(_))
    }

    /// Whether every agent has reached its next snapshot step or the run's end.
    pub(super) fn segment_done(&self, total: u64) -> bool {
        self.agents.iter().all(|a| {
            let steps = a.progress.env_steps;
            steps >= total || steps >= a.progress.next_snapshot(&a.config.schedule)
        })
    }

    /// Opens collection, each agent up to its next snapshot (or the run's end).
    fn open_collection(&mut self, total: u64) {
        self.state.counters.set_phase(Phase::Training);
        let budgets = self
            .agents
            .iter()
            .map(|a| a.progress.next_snapshot(&a.config.schedule).min(total))
            .collect();
        if let Feed::Free(collection) = &mut self.feed {
            collection.open(1, budgets);
        }
        self.serve_askers();
    }

    /// Stops new training work, waits for the episodes in flight and catches up on updates.
    fn finish_in_flight(&mut self, rates: &mut [Rates]) -> Phased<()> {
        if let Feed::Free(collection) = &mut self.feed {
            collection.close();
        }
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

    /// Updates due now: what the rate limiters allow (a population updates as often as its agent
    /// furthest behind allows); in deterministic mode what SAC's schedule allows for the
    /// transitions in the buffers (the limiters also count episodes still held back).
    fn updates_due(&self) -> u64 {
        let due = match self.feed {
            Feed::Free(_) => self
                .state
                .agents
                .iter()
                .map(|lane| lane.limiter.updates_due())
                .min(),
            Feed::Scheduled(_) => self
                .agents
                .iter()
                .map(|a| {
                    a.config
                        .sac
                        .update_schedule()
                        .updates_due(a.progress.env_steps)
                })
                .min()
                .map(|target| target.saturating_sub(self.sac.updates_done)),
        };
        due.unwrap_or(0)
    }

    /// Runs up to `limit` of the updates due ([`Orchestrator::updates_due`]); returns how many
    /// ran. Between two updates it looks for a stop request and handles waiting events, so that
    /// neither a stop nor an actor asking for work waits for a long burst of updates.
    pub(super) fn run_due_updates(&mut self, limit: u64, rates: &mut [Rates]) -> Phased<u64> {
        let batch_size = self.agents[0].config.sac.batch_size;
        let due = self.updates_due().min(limit);
        let mut ran = 0;
        for _ in 0..due {
            self.handle_waiting_events()?;
            let updates = self.sac.updates_done;
            let Some(batch) = self.population_batch(batch_size, updates) else {
                break;
            };
            let tuners: Vec<&FineTuner> = self.agents.iter().map(|a| &a.finetuner).collect();
            let metrics = FineTuner::update_population(&tuners, &mut self.sac, &batch);
            for lane in &self.state.agents {
                lane.limiter.record_update();
            }
            ran += 1;
            let updates = self.sac.updates_done;
            self.state
                .counters
                .updates_done
                .store(updates, Ordering::Relaxed);
            let schedule = &self.agents[0].config.schedule;
            let (broadcast, log) = (
                updates.is_multiple_of(schedule.broadcast_interval_updates),
                updates.is_multiple_of(schedule.metrics_interval_updates),
            );
            // In deterministic mode the schedule publishes, after each round's updates.
            if broadcast && !self.is_scheduled() {
                self.publish_policies();
            }
            if log {
                for (index, m) in metrics.iter().enumerate() {
                    self.metrics_row(index, m, &mut rates[index])?;
                }
            }
            // The learner caught up a little: actors held back by the limiter may collect again.
            self.serve_askers();
        }
        self.handle_waiting_events()?;
        Ok(ran)
    }

    /// One batch of `batch_size` rows per agent, agent by agent (`None` while a buffer holds too
    /// few rows).
    fn population_batch(&mut self, batch_size: usize, updates: u64) -> Option<Transitions> {
        let mut batches = Vec::with_capacity(self.agents.len());
        for agent in &mut self.agents {
            batches.push(
                agent
                    .finetuner
                    .batch(&mut agent.replay, batch_size, updates)?,
            );
        }
        if batches.len() == 1 {
            return batches.pop();
        }
        let first = &batches[0];
        let mut all =
            Transitions::with_capacity(first.obs_dim, first.act_dim, first.len() * batches.len());
        for batch in &batches {
            all.append(batch)
                .expect("the agents share their dimensions");
        }
        Some(all)
    }

    fn metrics_row(
        &mut self,
        index: usize,
        m: &UpdateMetrics,
        rates: &mut Rates,
    ) -> anyhow::Result<()> {
        let elapsed = rates.since.elapsed().as_secs_f64().max(1e-9);
        let updates = self.sac.updates_done;
        let staleness = match self.feed {
            Feed::Free(_) => self.state.agents[index].staleness.mean(),
            Feed::Scheduled(_) => self.scheduled_staleness(),
        };
        let agent = &mut self.agents[index];
        let env_steps = agent.progress.env_steps;
        let mean_reward = agent.progress.mean_recent_reward();
        agent.metrics_log.row(&MetricsRow {
            updates,
            env_steps,
            losses_critic: m.critic_loss,
            losses_policy: m.policy_loss,
            charts_alpha: m.alpha,
            charts_q_mean: m.q_mean,
            charts_mean_episode_reward: mean_reward,
            charts_mean_staleness: staleness,
            updates_per_s: (updates - rates.updates) as f64 / elapsed,
            env_steps_per_s: (env_steps - rates.env_steps) as f64 / elapsed,
        })?;
        *rates = Rates::new(updates, env_steps);
        Ok(())
    }

    pub(super) fn progress_line(&mut self, total: u64, (t0, steps0): (Instant, u64)) {
        if self.last_progress_line.elapsed() < PROGRESS_EVERY {
            return;
        }
        self.last_progress_line = Instant::now();
        let agents = self.agents.len() as u64;
        // An agent past the end counts as done, not as ahead of the others.
        let steps: u64 = self
            .agents
            .iter()
            .map(|a| a.progress.env_steps.min(total))
            .sum();
        let total = total * agents;
        let rate = steps.saturating_sub(steps0) as f64 / t0.elapsed().as_secs_f64().max(1e-9);
        let eta_s = if rate > 0.0 {
            (total.saturating_sub(steps)) as f64 / rate
        } else {
            f64::INFINITY
        };
        let population = if agents > 1 {
            format!(" ({agents} agents together)")
        } else {
            String::new()
        };
        tracing::info!(
            "training: {steps}/{total} env steps{population} ({:.0} %), {} updates, {rate:.0} env steps/s, alpha {:.3}, staleness {:.2}, ETA {eta_s:.0} s",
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
    crate::orchestrator::learning_curve::learning_curve(&run.csv("eval.csv"), &run.learning_curve())
}
