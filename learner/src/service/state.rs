//! The state the service shares with the orchestrator: run description, actors, task board,
//! rate limiter, weights, and the orchestrator's events: [`RunEvent`] over one channel into the
//! [`EventInbox`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{mpsc, Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use common::env_config::EnvConfig;
use common::proto::{task, Capabilities, EpisodeReport};
use common::shutdown::Shutdown;
use tokio::sync::Notify;

use crate::service::counters::{RunCounters, Staleness};
use crate::service::rate_limiter::RateLimiter;
use crate::service::registry::Registry;
use crate::service::task_board::{CompletedTask, TaskBoard, TaskError, WorkItem};
use crate::service::validation::Dimensions;
use crate::service::weights::WeightsBroadcast;

/// What every actor is told about the run when it registers.
#[derive(Debug, Clone)]
pub struct RunDescription {
    /// Run name (folder under `runs/`).
    pub run_name: String,
    /// Seed of every random stream of the run.
    pub run_seed: u64,
    /// The `[env]` table of the run config, as TOML.
    pub env_config_toml: String,
    /// Observation and action lengths.
    pub dims: Dimensions,
    /// Name of each observation component.
    pub observation_names: Vec<String>,
    /// Task lease length.
    pub lease: Duration,
}

impl RunDescription {
    /// The description of a run of `env`, with the dimensions and names its observation layout gives.
    pub fn new(env: &EnvConfig, run_name: String, run_seed: u64, lease: Duration) -> Self {
        Self {
            run_name,
            run_seed,
            env_config_toml: env.to_toml_string(),
            dims: Dimensions {
                observation_dim: env.observation_dim(),
                action_dim: env.action_dim(),
            },
            observation_names: env.observation_names(),
            lease,
        }
    }
}

/// A finished episode handed to the orchestrator: the task with its transitions and the report.
#[derive(Debug)]
pub struct CompletedEpisode {
    /// The task and its transitions.
    pub task: CompletedTask,
    /// The actor's summary.
    pub report: EpisodeReport,
}

/// One agent's part of the service: the schedule of its updates and the broadcast of its policy.
/// A single-agent run has one; a population run one per agent (`docs/runtime.md`, "Populations").
#[derive(Debug)]
pub struct AgentLane {
    /// Insert/update schedule of this agent (its inserts, its updates).
    pub limiter: Arc<RateLimiter>,
    /// Newest policy weights of this agent.
    pub weights: WeightsBroadcast,
    /// Staleness of this agent's committed training transitions (its own versions).
    pub staleness: Staleness,
}

/// Everything the gRPC handlers and the orchestrator share.
pub struct SharedState {
    /// The run as actors see it.
    pub run: RunDescription,
    /// Progress counters for `Status`.
    pub counters: Arc<RunCounters>,
    /// The agents the learner trains, by index (`Task.agent`): one for a single-agent run.
    pub agents: Vec<AgentLane>,
    board: Mutex<TaskBoard>,
    registry: Mutex<Registry>,
    finished: AtomicBool,
    events: mpsc::Sender<RunEvent>,
    work_added: Notify,
}

impl SharedState {
    /// New state for one agent per limiter in `limiters` (at least one); its events go to the
    /// returned inbox (the orchestrator's).
    pub fn new(
        run: RunDescription,
        counters: Arc<RunCounters>,
        limiters: Vec<Arc<RateLimiter>>,
    ) -> (Arc<Self>, EventInbox) {
        assert!(!limiters.is_empty(), "a run trains at least one agent");
        let population = limiters.len() as u32;
        let agents = limiters
            .into_iter()
            .enumerate()
            .map(|(index, limiter)| AgentLane {
                limiter,
                weights: WeightsBroadcast::new(index as u32, population),
                staleness: Staleness::default(),
            })
            .collect();
        let (events, receiver) = mpsc::channel();
        let state = Arc::new(Self {
            board: Mutex::new(TaskBoard::new(run.lease, run.dims)),
            run,
            counters,
            agents,
            registry: Mutex::new(Registry::default()),
            finished: AtomicBool::new(false),
            events,
            work_added: Notify::new(),
        });
        let inbox = EventInbox::new(receiver, state.clone());
        (state, inbox)
    }

    /// The lane of agent `index`, if the run has that agent.
    pub fn agent(&self, index: u32) -> Option<&AgentLane> {
        self.agents.get(index as usize)
    }

    /// The policy version every agent has reached: the lowest of the agents' newest (0 while one
    /// has published nothing).
    pub fn policy_version(&self) -> u64 {
        self.agents
            .iter()
            .map(|a| a.weights.version())
            .min()
            .unwrap_or(0)
    }

    /// Online transitions committed to the agents' buffers, all agents together.
    pub fn env_steps(&self) -> u64 {
        self.agents.iter().map(|a| a.limiter.inserted()).sum()
    }

    /// The task board (short critical sections only).
    pub fn board(&self) -> MutexGuard<'_, TaskBoard> {
        self.board.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The actor registry (short critical sections only).
    pub fn registry(&self) -> MutexGuard<'_, Registry> {
        self.registry.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Tells the orchestrator something happened.
    pub fn send_event(&self, event: RunEvent) {
        // The inbox lives as long as the run; after it is gone no one is left to tell.
        let _ = self.events.send(event);
    }

    /// Queues work for actors and wakes the handlers waiting for some.
    pub fn enqueue(&self, items: impl IntoIterator<Item = WorkItem>) {
        let mut board = self.board();
        for item in items {
            board.push(item);
        }
        drop(board);
        self.work_added.notify_waiters();
    }

    /// Signalled whenever work is queued (handlers wait on it after asking for work).
    pub fn work_added(&self) -> &Notify {
        &self.work_added
    }

    /// Registers an actor; returns its id.
    pub fn register(&self, name: String, capabilities: Capabilities) -> u64 {
        let actor_id = {
            let mut registry = self.registry();
            let id = registry.register(name, capabilities, Instant::now());
            self.counters
                .actors_registered
                .store(registry.len() as u64, Ordering::Relaxed);
            id
        };
        self.send_event(RunEvent::ActorRegistered { actor_id });
        actor_id
    }

    /// Marks the run as over: actors are told to shut down.
    pub fn finish(&self) {
        self.finished.store(true, Ordering::Release);
    }

    /// Forgets an actor that was told to shut down.
    pub fn deregister(&self, actor_id: u64) {
        {
            let mut registry = self.registry();
            registry.remove(actor_id);
            self.counters
                .actors_registered
                .store(registry.len() as u64, Ordering::Relaxed);
        }
        self.send_event(RunEvent::ActorLeft { actor_id });
    }

    /// Whether the run is over.
    pub fn is_finished(&self) -> bool {
        self.finished.load(Ordering::Acquire)
    }

    /// Commits a reported episode: closes its task, counts it and hands it to the orchestrator,
    /// all under the board's lock, so that once the board is closed every commit ever acknowledged
    /// is already in the orchestrator's inbox. Returns the transitions committed (0 for a repeated
    /// report).
    pub fn commit(&self, report: EpisodeReport) -> Result<u64, TaskError> {
        let mut board = self.board();
        if board.is_completed(report.task_id) {
            // A retried report after a lost reply: idempotent, nothing is committed twice.
            return Ok(0);
        }
        let completed = board.complete(report.actor_id, report.task_id, report.batches_sent)?;
        let committed = completed.transitions.len() as u64;
        let collects = !matches!(completed.item.work, task::Work::Evaluate(_));
        if collects && committed != u64::from(report.steps) {
            tracing::warn!(
                task_id = report.task_id,
                steps = report.steps,
                committed,
                "episode report's step count differs from its transitions"
            );
        }
        let counters = &self.counters;
        counters.episodes_completed.fetch_add(1, Ordering::Relaxed);
        counters
            .transitions_received
            .fetch_add(committed, Ordering::Relaxed);
        if completed.item.is_training() {
            // Counted here, at commit, not when the orchestrator gets to it: the rate limiter and
            // the step budget must see every committed step at once, or fast actors overshoot.
            let lane = &self.agents[completed.item.agent.index as usize];
            lane.limiter.record_inserts(committed);
            let learner_version = lane.weights.version();
            for (version, count) in &completed.batch_versions {
                let staleness = learner_version.saturating_sub(*version);
                counters.record_staleness(staleness, u64::from(*count));
                lane.staleness.record(staleness, u64::from(*count));
            }
        }
        self.send_event(RunEvent::EpisodeCommitted(Box::new(CompletedEpisode {
            task: completed,
            report,
        })));
        Ok(committed)
    }

    /// When the first lease or actor runs out unless heard from: the orchestrator's next wake-up.
    pub fn next_deadline(&self) -> Option<Instant> {
        let silence = self.registry().next_silence(self.run.lease);
        let lease = self.board().next_expiry();
        match (silence, lease) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// Abandons expired leases and forgets silent actors; returns how many tasks were re-issued.
    pub fn expire(&self, now: Instant) -> usize {
        let silent = self.registry().drop_silent(now, self.run.lease);
        let mut board = self.board();
        let expired = board.expire(now);
        if !expired.is_empty() {
            tracing::warn!(tasks = ?expired, "leases expired; the work is re-issued");
        }
        let mut reissued = expired.len();
        for actor in silent {
            tracing::warn!(actor, "actor silent past its lease; forgotten");
            reissued += board.release_actor(actor);
        }
        self.counters
            .actors_registered
            .store(self.registry().len() as u64, Ordering::Relaxed);
        self.counters
            .tasks_reissued
            .store(board.reissued(), Ordering::Relaxed);
        drop(board);
        if reissued > 0 {
            self.work_added.notify_waiters();
        }
        reissued
    }
}

// ---- events: what the service tells the orchestrator ----
//
// What the service tells the orchestrator: one enum of events over one channel.
//
// The gRPC handlers never decide what work exists. They register actors, lease what is queued,
// stage and commit episodes, and report each of these as a [`RunEvent`]; the orchestrator, the one
// component that decides, blocks on its [`EventInbox`] and reacts (queues training work for an
// actor that asked, takes a committed episode into the replay buffer, stops). Lease expiry is a
// deadline, not a poll: the inbox waits until the first lease or actor could run out, or until an
// event arrives, whichever is first, and expires what is due when it wakes.
//
// The channel is `std::sync::mpsc`: the orchestrator is a blocking thread and needs a receive with
// a timeout; sending never blocks, so handlers may send while they hold the task board's lock.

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

    /// An event if one is waiting; never blocks. Leases and actors past their deadline are
    /// expired first.
    pub fn try_next(&mut self) -> Option<RunEvent> {
        self.expire_if_due();
        self.receiver.try_recv().ok()
    }

    /// Expires what is due. Deadlines must not wait for a quiet moment: while other actors keep
    /// sending events (or the orchestrator runs updates between them), the receive never times
    /// out, and a dead actor's lease would otherwise outlive its deadline by minutes.
    fn expire_if_due(&self) {
        let now = Instant::now();
        if self.state.next_deadline().is_some_and(|due| due <= now) {
            self.state.expire(now);
        }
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
            Ok(event) => {
                self.expire_if_due();
                Some(event)
            }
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
