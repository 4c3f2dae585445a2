//! How the orchestrator takes in what the service reports: it sleeps on its inbox until an event
//! or a lease deadline, queues training work for actors that ask ([`super::collection`], or the
//! deterministic [`super::schedule`]), takes committed training episodes into the replay buffer
//! whatever the phase (in deterministic mode: holds them for their turn), and hands every other
//! committed episode to the phase that waits for it. A stop request ends the phase in progress.

use std::sync::atomic::Ordering;
use std::time::Instant;

use super::collection::Collector;
use super::{Feed, Halt, Orchestrator, Phased};
use crate::records::training_csv::TrainingRow;
use crate::service::state::{CompletedEpisode, RunEvent};

impl Orchestrator {
    /// Fails with [`Halt::Stopped`] once a stop is requested.
    pub(super) fn check_stop(&self) -> Phased<()> {
        if self.shutdown.is_requested() {
            Err(Halt::Stopped)
        } else {
            Ok(())
        }
    }

    /// Waits for events and handles them until one brings an episode other than a training one,
    /// which is returned; `None` when a lease deadline passed first.
    pub(super) fn next_episode(&mut self) -> Phased<Option<CompletedEpisode>> {
        self.check_stop()?;
        let mut event = self.inbox.wait(None);
        while let Some(current) = event {
            if let Some(episode) = self.handle(current)? {
                return Ok(Some(episode));
            }
            event = self.inbox.try_next();
        }
        Ok(None)
    }

    /// Handles every event already waiting, without blocking; episodes other than training ones
    /// have no place outside their phase and are dropped.
    pub(super) fn handle_waiting_events(&mut self) -> Phased<()> {
        self.check_stop()?;
        while let Some(event) = self.inbox.try_next() {
            if let Some(episode) = self.handle(event)? {
                tracing::warn!(work = ?episode.task.item.work, "unexpected episode outside its phase; ignored");
            }
        }
        Ok(())
    }

    /// Reacts to one event; a committed episode that is not a training one is handed back.
    fn handle(&mut self, event: RunEvent) -> Phased<Option<CompletedEpisode>> {
        match event {
            RunEvent::EpisodeCommitted(episode) if episode.task.item.is_training() => {
                self.take_training(episode);
            }
            RunEvent::EpisodeCommitted(episode) => return Ok(Some(*episode)),
            RunEvent::WorkWanted {
                actor_id,
                policy_version,
            } => {
                match &mut self.feed {
                    Feed::Free(collection) => collection.asked(actor_id, policy_version),
                    Feed::Scheduled(schedule) => schedule.asked(actor_id),
                }
                self.serve_askers();
            }
            RunEvent::ActorRegistered { actor_id } => tracing::debug!(actor_id, "actor joined"),
            RunEvent::ActorLeft { actor_id } => match &mut self.feed {
                Feed::Free(collection) => collection.forget(actor_id),
                Feed::Scheduled(schedule) => schedule.forget(actor_id),
            },
            RunEvent::ShutdownRequested => return Err(Halt::Stopped),
        }
        Ok(None)
    }

    /// Queues the training episodes the waiting actors may collect now.
    pub(super) fn serve_askers(&mut self) {
        let Feed::Free(collection) = &mut self.feed else {
            self.serve_scheduled();
            return;
        };
        let mut agents: Vec<Collector<'_>> = self
            .agents
            .iter_mut()
            .zip(&self.state.agents)
            .map(|(agent, lane)| Collector {
                limiter: &lane.limiter,
                tag: agent.tag,
                next_episode: &mut agent.progress.training_episodes,
            })
            .collect();
        let items = collection.generate(&mut agents);
        if !items.is_empty() {
            self.state.enqueue(items);
        }
    }

    /// A committed training episode: into its agent's replay buffer at once (free mode), or
    /// held until its turn (deterministic mode).
    pub(super) fn take_training(&mut self, episode: Box<CompletedEpisode>) {
        match &mut self.feed {
            Feed::Free(collection) => {
                let index = episode.task.item.agent.index as usize;
                collection.committed(index, episode.task.transitions.len() as u64);
                self.accept_training(&episode);
            }
            Feed::Scheduled(schedule) => {
                if !schedule.hold(episode) {
                    tracing::debug!("a training episode of a round taken already, or past the run's end; dropped");
                }
            }
        }
    }

    /// Inserts a committed training episode into its agent's replay buffer.
    pub(super) fn accept_training(&mut self, episode: &CompletedEpisode) {
        let transitions = &episode.task.transitions;
        let index = episode.task.item.agent.index as usize;
        let agent = &mut self.agents[index];
        if let Err(error) = agent.replay.insert(transitions) {
            tracing::error!(%error, "replay insert failed; episode dropped");
            return;
        }
        agent.progress.env_steps += transitions.len() as u64;
        let steps = f64::from(episode.report.steps.max(1));
        let mean_reward = episode.report.episode_return / steps;
        agent.progress.record_episode_reward(mean_reward);
        agent.progress.reward_sum += episode.report.episode_return;
        let row = TrainingRow {
            env_steps: agent.progress.env_steps,
            episode_steps: transitions.len() as u64,
            mean_reward,
            cumulative_mean_reward: agent.progress.reward_sum
                / agent.progress.env_steps.max(1) as f64,
        };
        if let Err(error) = agent.training_log.row(&row) {
            tracing::error!(%error, "training.csv row not written");
        }
        let replayed: u64 = self.agents.iter().map(|a| a.replay.len() as u64).sum();
        self.state
            .counters
            .replay_size
            .store(replayed, Ordering::Relaxed);
    }

    /// After the run, waits until every actor has been told to shut down (they learn it at their
    /// next `NextTask`) or has gone silent, for at most two lease lengths.
    pub(super) fn drain_actors(&mut self) {
        let deadline = Instant::now() + 2 * self.state.run.lease;
        while !self.state.registry().is_empty() {
            if Instant::now() >= deadline || self.shutdown.is_requested() {
                tracing::warn!(
                    actors = self.state.registry().len(),
                    "actors still registered after the run; stopping anyway"
                );
                return;
            }
            if let Some(RunEvent::ShutdownRequested) = self.inbox.wait(Some(deadline)) {
                return;
            }
        }
    }
}
