//! The orchestrator's end of the event channel, which also drives lease expiry.
//!
//! Lease expiry is a deadline, not a poll: [`EventInbox::wait`] blocks until the first lease or
//! actor could run out, or until an event arrives, whichever is first, and expires what is due
//! when it wakes. The channel is `std::sync::mpsc`: the orchestrator is a blocking thread and needs
//! a receive with a timeout; sending never blocks, so handlers may send while they hold the task
//! board's lock.

use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::shutdown::Shutdown;

use crate::service::counters::RunCounters;
use crate::service::events::RunEvent;
use crate::service::rate_limiter::RateLimiter;
use crate::service::state::{RunDescription, SharedState};

/// Shortest wait when a deadline is already due but nothing expired yet (a lease counts as expired
/// at its deadline, an actor as silent just after it).
const MIN_WAIT: Duration = Duration::from_millis(1);

/// The orchestrator's end of the channel; it also drives lease expiry.
pub struct EventInbox {
    receiver: Receiver<RunEvent>,
    state: Arc<SharedState>,
}

impl EventInbox {
    /// The shared state of a run and the inbox of its events (the orchestrator's).
    pub fn open(
        run: RunDescription,
        counters: Arc<RunCounters>,
        limiter: Arc<RateLimiter>,
    ) -> (Arc<SharedState>, Self) {
        let (state, receiver) = SharedState::new(run, counters, limiter);
        let inbox = Self {
            receiver,
            state: state.clone(),
        };
        (state, inbox)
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
