//! What the service tells the orchestrator: one enum of events over one channel.
//!
//! The gRPC handlers never decide what work exists. They register actors, lease what is queued,
//! stage and commit episodes, and report each of these as a [`RunEvent`]; the orchestrator, the one
//! component that decides, blocks on its [`EventInbox`] and reacts (queues training work for an
//! actor that asked, takes a committed episode into the replay buffer, stops). Lease expiry is a
//! deadline, not a poll: the inbox waits until the first lease or actor could run out, or until an
//! event arrives, whichever is first, and expires what is due when it wakes.
//!
//! The channel is `std::sync::mpsc`: the orchestrator is a blocking thread and needs a receive with
//! a timeout; sending never blocks, so handlers may send while they hold the task board's lock.

use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::shutdown::Shutdown;

use crate::service::state::{CompletedEpisode, SharedState};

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

/// Shortest wait when a deadline is already due but nothing expired yet (a lease counts as expired
/// at its deadline, an actor as silent just after it).
const MIN_WAIT: Duration = Duration::from_millis(1);

/// The orchestrator's end of the channel; it also drives lease expiry.
pub struct EventInbox {
    receiver: Receiver<RunEvent>,
    state: Arc<SharedState>,
}

impl EventInbox {
    /// The receiving end for `state`'s events.
    pub(crate) fn new(receiver: Receiver<RunEvent>, state: Arc<SharedState>) -> Self {
        Self { receiver, state }
    }

    /// An event if one is waiting; never blocks.
    pub fn try_next(&mut self) -> Option<RunEvent> {
        self.receiver.try_recv().ok()
    }

    /// The next event, blocking until it comes; `None` when a lease or actor deadline passed (what
    /// was due is expired, its work queued again) or `until` was reached first.
    pub fn wait(&mut self, until: Option<Instant>) -> Option<RunEvent> {
        let deadline = match (self.state.next_deadline(), until) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let received = match deadline {
            None => self
                .receiver
                .recv()
                .map_err(|_| RecvTimeoutError::Disconnected),
            Some(deadline) => {
                let wait = deadline.saturating_duration_since(Instant::now());
                self.receiver.recv_timeout(wait.max(MIN_WAIT))
            }
        };
        match received {
            Ok(event) => Some(event),
            Err(RecvTimeoutError::Timeout) => {
                self.state.expire(Instant::now());
                None
            }
            // The state holds a sender as long as this inbox lives, so this cannot happen.
            Err(RecvTimeoutError::Disconnected) => None,
        }
    }

    /// With no orchestrator (`learner serve`): keeps expiring leases and silent actors, ignoring
    /// every other event, until a stop is requested. Blocking; run it on its own thread.
    pub fn expire_until_shutdown(mut self) {
        loop {
            if let Some(RunEvent::ShutdownRequested) = self.wait(None) {
                return;
            }
        }
    }
}

/// Hands a stop request to the orchestrator as [`RunEvent::ShutdownRequested`] (spawn it as a task):
/// the blocking orchestrator may be asleep on its inbox, and this wakes it.
pub async fn relay_shutdown(state: Arc<SharedState>, shutdown: Shutdown) {
    shutdown.requested().await;
    state.send_event(RunEvent::ShutdownRequested);
}
