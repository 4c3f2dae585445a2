//! The state the service shares with the orchestrator: run description, actors, task board,
//! rate limiter, weights and the channel of completed episodes.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use common::env_config::EnvConfig;
use common::proto::EpisodeReport;
use tokio::sync::mpsc;

use crate::service::counters::RunCounters;
use crate::service::rate_limiter::RateLimiter;
use crate::service::registry::Registry;
use crate::service::task_board::{CompletedTask, TaskBoard, WorkItem, WorkKind};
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
    /// Whether evaluation tasks sample the policy's actions (`schedule.stochastic_evaluation`).
    pub stochastic_evaluation: bool,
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
            stochastic_evaluation: true,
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

/// Training work is generated on demand while this is open.
#[derive(Debug, Default)]
pub struct TrainingGate {
    open: AtomicBool,
    min_policy_version: AtomicU64,
    next_episode: AtomicU64,
    budget_transitions: AtomicU64,
}

impl TrainingGate {
    /// Opens the gate: training episodes need policy `min_policy_version`; collection stops once
    /// `budget_transitions` training transitions are committed (episodes in flight still finish).
    pub fn open(&self, min_policy_version: u64, budget_transitions: u64, first_episode: u64) {
        self.min_policy_version
            .store(min_policy_version, Ordering::Relaxed);
        self.budget_transitions
            .store(budget_transitions, Ordering::Relaxed);
        self.next_episode.store(first_episode, Ordering::Relaxed);
        self.open.store(true, Ordering::Release);
    }

    /// Stops generating training work.
    pub fn close(&self) {
        self.open.store(false, Ordering::Release);
    }

    /// Training episodes generated so far (the next episode's index).
    pub fn episodes_generated(&self) -> u64 {
        self.next_episode.load(Ordering::Relaxed)
    }
}

/// Everything the gRPC handlers and the orchestrator share.
pub struct SharedState {
    /// The run as actors see it.
    pub run: RunDescription,
    /// Progress counters for `Status`.
    pub counters: Arc<RunCounters>,
    /// Insert/update schedule.
    pub limiter: Arc<RateLimiter>,
    /// Newest policy weights.
    pub weights: WeightsBroadcast,
    /// On-demand training work.
    pub training: TrainingGate,
    board: Mutex<TaskBoard>,
    registry: Mutex<Registry>,
    finished: AtomicBool,
    completed: mpsc::UnboundedSender<CompletedEpisode>,
}

impl SharedState {
    /// New state; completed episodes go to the returned receiver (the orchestrator's inbox).
    pub fn new(
        run: RunDescription,
        counters: Arc<RunCounters>,
        limiter: Arc<RateLimiter>,
    ) -> (Arc<Self>, mpsc::UnboundedReceiver<CompletedEpisode>) {
        let (completed, inbox) = mpsc::unbounded_channel();
        let state = Self {
            board: Mutex::new(TaskBoard::new(run.lease, run.dims)),
            run,
            counters,
            limiter,
            weights: WeightsBroadcast::new(),
            training: TrainingGate::default(),
            registry: Mutex::new(Registry::default()),
            finished: AtomicBool::new(false),
            completed,
        };
        (Arc::new(state), inbox)
    }

    /// The task board (short critical sections only).
    pub fn board(&self) -> MutexGuard<'_, TaskBoard> {
        self.board.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The actor registry (short critical sections only).
    pub fn registry(&self) -> MutexGuard<'_, Registry> {
        self.registry.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues work for actors.
    pub fn enqueue(&self, item: WorkItem) {
        self.board().push(item);
    }

    /// Marks the run as over: actors are told to shut down.
    pub fn finish(&self) {
        self.training.close();
        self.finished.store(true, Ordering::Release);
    }

    /// Forgets an actor that was told to shut down.
    pub fn deregister(&self, actor_id: u64) {
        let mut registry = self.registry();
        registry.remove(actor_id);
        self.counters
            .actors_registered
            .store(registry.len() as u64, Ordering::Relaxed);
    }

    /// Whether the run is over.
    pub fn is_finished(&self) -> bool {
        self.finished.load(Ordering::Acquire)
    }

    /// Hands a completed episode to the orchestrator.
    pub fn deliver(&self, episode: CompletedEpisode) {
        // The receiver lives as long as the run; a send after it is gone has no one to tell.
        let _ = self.completed.send(episode);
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
        reissued
    }

    /// A new training work item for an actor that `accepts` it, if the gate is open, the budget
    /// not spent and the learner not too far behind; `None` otherwise. Nothing is generated for an
    /// actor that could not take it (e.g. one still waiting for its first weights), so no work piles
    /// up in the queue behind the gate.
    pub fn generate_training_work(&self, accepts: impl Fn(&WorkItem) -> bool) -> Option<WorkItem> {
        let gate = &self.training;
        if !gate.open.load(Ordering::Acquire) || !self.limiter.may_collect() {
            return None;
        }
        let budget = gate.budget_transitions.load(Ordering::Relaxed);
        if self.limiter.inserted() >= budget {
            return None;
        }
        let mut item = WorkItem {
            kind: WorkKind::Training {
                min_policy_version: gate.min_policy_version.load(Ordering::Relaxed),
            },
            episode_seed: 0,
        };
        if !accepts(&item) {
            return None;
        }
        let episode = gate.next_episode.fetch_add(1, Ordering::Relaxed);
        item.episode_seed =
            crate::trainer::seeds::training_episode_seed(self.run.run_seed, episode);
        Some(item)
    }
}
