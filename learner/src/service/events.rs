//! What the service tells the orchestrator: one enum of events over one channel.
//!
//! The gRPC handlers never decide what work exists. They register actors, lease what is queued,
//! stage and commit episodes, and report each of these as a [`RunEvent`]; the orchestrator, the one
//! component that decides, waits for them on its inbox ([`crate::service::inbox`]) and reacts
//! (queues training work for an actor that asked, takes a committed episode into the replay
//! buffer, stops).

use common::proto::EpisodeReport;

use crate::service::task_board::CompletedTask;

/// Something that happened on the service side.
#[derive(Debug)]
pub enum RunEvent {
    /// An actor registered.
    ActorRegistered {
        /// Its new id.
        actor_id: u64,
    },
    /// An actor asked for work and nothing queued suited it.
    WorkWanted {
        /// Who asked.
        actor_id: u64,
        /// The policy version it holds (training work needs a minimum version).
        policy_version: u64,
    },
    /// A task completed and its transitions were committed.
    EpisodeCommitted(Box<CompletedEpisode>),
    /// An actor was told the run is over and left.
    ActorLeft {
        /// Its id.
        actor_id: u64,
    },
    /// The process was asked to stop (SIGTERM, SIGINT).
    ShutdownRequested,
}

/// A finished episode handed to the orchestrator: the task with its transitions and the report.
#[derive(Debug)]
pub struct CompletedEpisode {
    /// The task and its transitions.
    pub task: CompletedTask,
    /// The actor's summary.
    pub report: EpisodeReport,
}
