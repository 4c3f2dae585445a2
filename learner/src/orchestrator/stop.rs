//! What a requested stop keeps.
//!
//! The task board is closed first: from then on nothing is leased and no episode is committed, so
//! the episodes acknowledged before the close, all of which are in the inbox, are exactly the ones
//! the learner owes. The training ones go into the replay buffer; then, by phase:
//!
//! | stopped during | kept | `learner train --resume` |
//! |---|---|---|
//! | demonstrations | nothing (`demos.bin` is written only when the set is complete) | refuses: start the run again |
//! | pretraining | `demos/demos.bin` | pretrains again from those demonstrations |
//! | DAgger rounds | `demos/demos.bin` and the label files of the rounds done (`demos/dagger_round_<k>.bin`) | pretrains again, replays the rounds done from their labels, and collects the round it was in |
//! | evaluation, online SAC | a stop checkpoint `checkpoints/step_<N>/` (networks, optimiser, replay, `run_state.toml` with `interrupted = true`), unless the newest checkpoint already holds this state | continues from it |
//!
//! A population stops the same way, every agent at once: one stop checkpoint per agent folder.
//!
//! Episodes in flight are abandoned; their leases die with the process, and a resumed run starts
//! them again under new tasks. An evaluation round cut short leaves no rows in `eval.csv` and is run
//! again in full.

use super::{Feed, Orchestrator, RunOutcome};
use crate::service::state::RunEvent;

impl Orchestrator {
    /// Closes the board, keeps what can be kept and reports it.
    pub(super) fn stop(mut self) -> anyhow::Result<RunOutcome> {
        self.state.board().close();
        if let Feed::Free(collection) = &mut self.feed {
            collection.close();
        }
        // In deterministic mode they are only held: the resumed run collects them again.
        while let Some(event) = self.inbox.try_next() {
            if let RunEvent::EpisodeCommitted(episode) = event {
                if episode.task.item.is_training() {
                    self.take_training(episode);
                }
            }
        }
        let checkpoint = if !self.agents[0].progress.pretrained {
            if self
                .agents
                .iter()
                .all(|a| a.config.schedule.demo_episodes == 0 || a.run.demos().is_file())
            {
                tracing::info!("stopped before pretraining finished; --resume pretrains again from the demonstrations");
            } else {
                tracing::info!("stopped while collecting demonstrations; nothing to resume, start the run again");
            }
            None
        } else if self
            .agents
            .iter()
            .all(|a| a.saved == Some((a.progress.env_steps, self.sac.updates_done)))
        {
            tracing::info!("the newest checkpoint holds the current state; nothing more to save");
            self.agents[0].run.latest_checkpoint()?
        } else {
            for agent in &mut self.agents {
                agent.progress.interrupted = true;
                agent.progress.next_snapshot_step =
                    Some(agent.progress.next_snapshot(&agent.config.schedule));
            }
            self.save_checkpoints()?;
            self.agents[0].run.latest_checkpoint()?
        };
        let status = self.state.counters.status();
        let name = checkpoint
            .as_ref()
            .and_then(|dir| dir.file_name())
            .map_or("none".into(), |n| n.to_string_lossy().into_owned());
        // One parseable line for scripts and tests, like "run finished:".
        println!(
            "run stopped: env_steps={} updates={} episodes={} transitions={} tasks_reissued={} \
             batches_rejected={} checkpoint={name}",
            self.env_steps(),
            self.sac.updates_done,
            status.episodes_completed,
            status.transitions_received,
            status.tasks_reissued,
            status.batches_rejected,
        );
        Ok(RunOutcome::Stopped)
    }
}
