//! Phase 4 in deterministic mode (`[schedule] deterministic = true`; docs/runtime.md,
//! "Deterministic mode"): online SAC driven by the episode schedule of [`super::schedule`]
//! instead of the actors' pace.
//!
//! The loop, one round at a time: wait until round `r`'s episodes have all committed (later rounds
//! may commit first; they wait), insert them into the replay buffers in agent order, run every
//! update SAC's schedule allows for the buffers' size, publish the policy as version `2 + r`, take
//! a snapshot if one is due, hand out the rounds whose version now exists. The actors run while the
//! learner updates (up to `episodes_in_flight` rounds are out at once), so the cost of the schedule
//! is the time an actor waits for a version, not a lock around every step.
//!
//! What the run's outputs then depend on: the seeds, the config (`episodes_in_flight` included)
//! and the machine's arithmetic (libtorch runs on one thread in this mode, `learner train` sees
//! to it); not the number of actors, their speed, which of them ran what, a killed actor's
//! re-issued task, or a stop and resume. The `metrics.csv` column `charts_mean_staleness` holds
//! the schedule's staleness of the newest round (`min(r, W − 1)` versions), not a measured one.
//!
//! Checkpoints keep, beside the networks, every policy version a round not yet in the buffers may
//! still need (`policy_v<N>.safetensors`, listed in `run_state.toml`), so that a resumed or
//! branched run hands those rounds out with the same weights as the uninterrupted run did.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use common::proto::Phase;

use super::progress::KeptPolicy;
use super::schedule::EpisodeSchedule;
use super::training::Rates;
use super::{Feed, Orchestrator, Phased};
use crate::service::task_board::WorkItem;

impl Orchestrator {
    /// Runs online SAC by the schedule until every agent has `total` steps in its buffer.
    pub(super) fn train_scheduled(
        &mut self,
        total: u64,
        rates: &mut [Rates],
        started: (Instant, u64),
    ) -> Phased<()> {
        self.state.counters.set_phase(Phase::Training);
        loop {
            // The updates of the rounds in the buffers (a stop checkpoint may have cut them
            // short), then the policy after them, once per round.
            while self.run_due_updates(u64::MAX, rates)? > 0 {}
            if self.agents[0].progress.policy_version < 1 + self.rounds_taken() {
                self.publish_policies();
            }
            if self.agents.iter().all(|a| a.progress.env_steps >= total) {
                // Rounds handed out past the end are never taken.
                self.state.board().withdraw(WorkItem::is_training);
                return Ok(());
            }
            if self.segment_done(total) {
                self.snapshot()?;
                self.state.counters.set_phase(Phase::Training);
            }
            self.serve_askers();
            while !self.round_ready(total) {
                if let Some(episode) = self.next_episode()? {
                    tracing::warn!(work = ?episode.task.item.work, "unexpected episode during online training; ignored");
                }
                self.progress_line(total, started);
            }
            self.take_round(total);
        }
    }

    /// The deterministic schedule (`None` in free mode).
    fn schedule(&self) -> Option<&EpisodeSchedule> {
        match &self.feed {
            Feed::Scheduled(schedule) => Some(schedule),
            Feed::Free(_) => None,
        }
    }

    /// Rounds in the replay buffers.
    fn rounds_taken(&self) -> u64 {
        self.schedule().map_or(0, EpisodeSchedule::taken)
    }

    /// Which agents still collect: those below `total` steps.
    fn collecting(&self, total: u64) -> Vec<bool> {
        self.agents
            .iter()
            .map(|a| a.progress.env_steps < total)
            .collect()
    }

    fn round_ready(&self, total: u64) -> bool {
        let collecting = self.collecting(total);
        self.schedule()
            .is_some_and(|schedule| schedule.round_ready(&collecting))
    }

    /// Inserts the next round into the agents' buffers, in agent order.
    fn take_round(&mut self, total: u64) {
        let collecting = self.collecting(total);
        let Feed::Scheduled(schedule) = &mut self.feed else {
            return;
        };
        let (round, episodes) = schedule.take_round(&collecting);
        for (_, episode) in episodes {
            self.accept_training(&episode);
        }
        for agent in &mut self.agents {
            agent.progress.training_episodes = round + 1;
        }
    }

    /// Queues the rounds the waiting actors may collect now.
    pub(super) fn serve_scheduled(&mut self) {
        let total = self.agents[0].config.schedule.total_env_steps;
        let collecting = self.collecting(total);
        let tags: Vec<_> = self.agents.iter().map(|a| a.tag).collect();
        let published = self.agents[0].progress.policy_version;
        let Feed::Scheduled(schedule) = &mut self.feed else {
            return;
        };
        let items = schedule.generate(published, &collecting, &tags);
        if !items.is_empty() {
            self.state.enqueue(items);
        }
    }

    /// The schedule's staleness of the newest round in the buffers, in versions.
    pub(super) fn scheduled_staleness(&self) -> f64 {
        let Some(schedule) = self.schedule() else {
            return 0.0;
        };
        match schedule.taken().checked_sub(1) {
            Some(round) => (1 + round - schedule.version_of(round)) as f64,
            None => 0.0,
        }
    }

    /// Writes the policy versions agent `index`'s unfinished rounds may still need into the
    /// checkpoint folder `dir`; returns what it wrote, for `run_state.toml`.
    pub(super) fn keep_policies(
        &self,
        index: usize,
        dir: &Path,
    ) -> anyhow::Result<Vec<KeptPolicy>> {
        let Some(schedule) = self.schedule() else {
            return Ok(Vec::new());
        };
        let kept = self.state.agents[index]
            .weights
            .kept_from(schedule.oldest_needed_version());
        let mut listed = Vec::with_capacity(kept.len());
        for weights in kept {
            let path = kept_policy_path(dir, weights.version);
            std::fs::write(&path, &weights.weights)
                .with_context(|| format!("writing {}", path.display()))?;
            listed.push(KeptPolicy {
                version: weights.version,
                learner_step: weights.learner_step,
            });
        }
        Ok(listed)
    }

    /// On resume in deterministic mode: every agent's kept versions back into its broadcast
    /// under their own numbers, the newest published, the others kept for `GetWeights`.
    pub(super) fn restore_kept_policies(&mut self) -> anyhow::Result<()> {
        for (agent, lane) in self.agents.iter_mut().zip(&self.state.agents) {
            let dir = agent
                .run
                .latest_checkpoint()?
                .context("a resumed run without a checkpoint")?;
            let kept = &agent.progress.kept_policies;
            let newest = kept.iter().map(|k| k.version).max().with_context(|| {
                format!(
                    "{} keeps no policy versions: it was written in free-running mode, and a \
                     deterministic run cannot continue it (`schedule.deterministic` cannot change \
                     mid-run)",
                    dir.display()
                )
            })?;
            for policy in kept {
                let path = kept_policy_path(&dir, policy.version);
                let bytes =
                    std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
                if policy.version == newest {
                    lane.weights
                        .publish(policy.version, policy.learner_step, bytes);
                } else {
                    lane.weights
                        .keep_older(policy.version, policy.learner_step, bytes);
                }
            }
            agent.progress.policy_version = newest;
        }
        Ok(())
    }
}

/// Where a checkpoint keeps policy version `version`.
pub fn kept_policy_path(dir: &Path, version: u64) -> std::path::PathBuf {
    dir.join(format!("policy_v{version}.safetensors"))
}
