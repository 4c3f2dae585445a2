//! The task board: work waiting for an actor, leases on work in progress, and the transitions each
//! leased task has sent so far.
//!
//! A unit of work (one episode) is a [`WorkItem`]. Leasing it to an actor creates a task with a fresh
//! id and a lease that expires unless the actor shows signs of life ([`TaskBoard::heartbeat`]). An
//! expired task is abandoned: its staged transitions are dropped and its work item goes back to the
//! front of the queue under a new task id, with the same episode seed, so the episode is simulated
//! again from the start. Transitions reach the learner's buffers only when a task completes
//! ([`TaskBoard::complete`]), which makes every count exact: no abandoned, partial or duplicate
//! episode is ever inserted, and a batch re-sent with the same `(task_id, sequence)` is ignored.

use std::collections::{HashMap, HashSet, VecDeque};
use std::time::{Duration, Instant};

use common::proto::{task, CollectExpert, CollectLabels, CollectTraining, Task};
use common::transitions::wire::BatchHeader;
use common::transitions::{Transitions, TransitionsError};

use crate::service::validation::Dimensions;

/// One episode of work, independent of who runs it.
///
/// What the episode is for is the wire message's own payload (`Task.work`: collect expert, collect
/// training, evaluate): the learner keeps no second form of it, so [`LeasedTask::to_wire`] is the one
/// conversion between the board and the protocol.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkItem {
    /// What the episode is for.
    pub work: task::Work,
    /// Seed of the episode's random streams; kept when the work is re-issued.
    pub episode_seed: u64,
    /// Whom the episode serves: the agent and its run seed (`Task.agent`, `Task.run_seed`).
    pub agent: AgentTag,
}

/// The agent a work item serves: its index in the learner's population (0 for a single agent)
/// and the seed of its run, which the actor uses for the episode's draws.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AgentTag {
    /// Index of the agent in the population.
    pub index: u32,
    /// Seed of the agent's run.
    pub run_seed: u64,
}

impl WorkItem {
    /// A demonstration episode with the steady-state expert, for `agent`'s demonstrations.
    pub fn expert(agent: AgentTag, episode_seed: u64) -> Self {
        Self {
            work: task::Work::CollectExpert(CollectExpert::default()),
            episode_seed,
            agent,
        }
    }

    /// This demonstration episode with its initial yaws drawn from `range_deg` instead of the
    /// environment's range (no change for other work or `None`).
    pub fn with_initial_yaws(mut self, range_deg: Option<[f64; 2]>) -> Self {
        if let (task::Work::CollectExpert(expert), Some(range)) = (&mut self.work, range_deg) {
            expert.initial_yaw_range_deg = range.to_vec();
        }
        self
    }

    /// A training episode with `agent`'s policy, at least its version `min_policy_version`.
    pub fn training(agent: AgentTag, min_policy_version: u64, episode_seed: u64) -> Self {
        Self {
            work: task::Work::CollectTraining(CollectTraining {
                min_policy_version,
                policy_version: 0,
            }),
            episode_seed,
            agent,
        }
    }

    /// A training episode with exactly version `policy_version` of `agent`'s policy (the
    /// deterministic schedule's episodes).
    pub fn scheduled_training(agent: AgentTag, policy_version: u64, episode_seed: u64) -> Self {
        Self {
            work: task::Work::CollectTraining(CollectTraining {
                min_policy_version: policy_version,
                policy_version,
            }),
            episode_seed,
            agent,
        }
    }

    /// A DAgger labelling episode: version `policy_version` of `agent`'s policy acts (the expert
    /// with probability `expert_share` per step) and the expert labels every step.
    pub fn labels(
        agent: AgentTag,
        policy_version: u64,
        expert_share: f64,
        episode_seed: u64,
    ) -> Self {
        Self {
            work: task::Work::CollectLabels(CollectLabels {
                policy_version,
                expert_share,
            }),
            episode_seed,
            agent,
        }
    }

    /// Whether this is a training (online collection) episode.
    pub fn is_training(&self) -> bool {
        matches!(self.work, task::Work::CollectTraining(_))
    }
}

/// A task handed to an actor.
#[derive(Debug, Clone, PartialEq)]
pub struct LeasedTask {
    /// The task id the actor quotes.
    pub task_id: u64,
    /// The work.
    pub item: WorkItem,
    /// Lease length.
    pub lease: Duration,
}

impl LeasedTask {
    /// The task as the actor receives it.
    pub fn to_wire(&self) -> Task {
        Task {
            task_id: self.task_id,
            episode_seed: self.item.episode_seed,
            lease_s: self.lease.as_secs_f64(),
            work: Some(self.item.work.clone()),
            agent: self.item.agent.index,
            run_seed: Some(self.item.agent.run_seed),
        }
    }
}

/// A task that completed: its work and every transition it sent, in sequence order.
#[derive(Debug)]
pub struct CompletedTask {
    /// The task id.
    pub task_id: u64,
    /// The actor that ran it.
    pub actor_id: u64,
    /// The work it did.
    pub item: WorkItem,
    /// All its transitions, in order.
    pub transitions: Transitions,
    /// Policy version quoted by each batch, with the batch's transition count.
    pub batch_versions: Vec<(u64, u32)>,
}

/// Why the board refused a call; the service maps it to a gRPC status.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    /// The task is unknown, abandoned, or leased to another actor.
    #[error("task {task_id} is not leased to actor {actor_id} (unknown, expired or re-issued)")]
    NotLeased {
        /// Task quoted.
        task_id: u64,
        /// Actor quoting it.
        actor_id: u64,
    },
    /// The report says more batches were sent than arrived.
    #[error("task {task_id}: the report counts {reported} batches but {received} arrived (sequences 0..{reported} expected)")]
    MissingBatches {
        /// Task quoted.
        task_id: u64,
        /// Batches the actor says it sent.
        reported: u32,
        /// Batches the learner holds.
        received: u32,
    },
    /// A batch's dimensions are not the run's.
    #[error("task {task_id}: {source}")]
    Dims {
        /// Task quoted.
        task_id: u64,
        /// The dimensions found and expected.
        source: TransitionsError,
    },
    /// A batch names another agent than its task serves.
    #[error("task {task_id} serves agent {task_agent}, the batch says agent {batch_agent}")]
    WrongAgent {
        /// Task quoted.
        task_id: u64,
        /// The agent of the task.
        task_agent: u32,
        /// The agent the batch names.
        batch_agent: u32,
    },
    /// The board is closed: the learner is stopping and commits nothing more.
    #[error("the learner is stopping; task {task_id} is not committed (it is re-issued after a restart)")]
    Closed {
        /// Task quoted.
        task_id: u64,
    },
}

/// A batch waiting for its task to complete.
struct StagedBatch {
    policy_version: u64,
    transitions: Transitions,
}

struct Lease {
    actor_id: u64,
    item: WorkItem,
    expires: Instant,
    batches: HashMap<u32, StagedBatch>,
}

/// Queue of work, leases and staged transitions. Not thread-safe by itself: the service keeps it
/// behind a mutex and every call is short.
pub struct TaskBoard {
    dims: Dimensions,
    queue: VecDeque<WorkItem>,
    leases: HashMap<u64, Lease>,
    completed: HashSet<u64>,
    next_task_id: u64,
    lease: Duration,
    reissued: u64,
    closed: bool,
}

/// What happened to a staged batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageOutcome {
    /// Stored for its task.
    Accepted,
    /// The same (task, sequence) had arrived already, or the task has completed; ignored.
    Duplicate,
}

impl TaskBoard {
    /// An empty board whose leases last `lease`, for transitions of the run's `dims`.
    pub fn new(lease: Duration, dims: Dimensions) -> Self {
        Self {
            dims,
            queue: VecDeque::new(),
            leases: HashMap::new(),
            completed: HashSet::new(),
            next_task_id: 1,
            lease,
            reissued: 0,
            closed: false,
        }
    }

    /// Closes the board for good: nothing more is leased or committed. Whoever holds the lock
    /// when this returns has seen every commit the board will ever make.
    pub fn close(&mut self) {
        self.closed = true;
    }

    /// Whether [`TaskBoard::close`] was called.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// Removes the queued (not leased) work matching `pred`; returns how many items.
    pub fn withdraw(&mut self, pred: impl Fn(&WorkItem) -> bool) -> usize {
        let before = self.queue.len();
        self.queue.retain(|item| !pred(item));
        before - self.queue.len()
    }

    /// When the first lease runs out, unless renewed before.
    pub fn next_expiry(&self) -> Option<Instant> {
        self.leases.values().map(|l| l.expires).min()
    }

    /// Adds work at the back of the queue.
    pub fn push(&mut self, item: WorkItem) {
        self.queue.push_back(item);
    }

    /// Work waiting for an actor.
    pub fn queued(&self) -> usize {
        self.queue.len()
    }

    /// Tasks leased and not yet completed.
    pub fn in_flight(&self) -> usize {
        self.leases.len()
    }

    /// Queued plus leased work matching `pred`.
    pub fn outstanding(&self, pred: impl Fn(&WorkItem) -> bool) -> usize {
        self.queue.iter().filter(|i| pred(i)).count()
            + self.leases.values().filter(|l| pred(&l.item)).count()
    }

    /// Tasks re-issued so far because their lease expired.
    pub fn reissued(&self) -> u64 {
        self.reissued
    }

    /// Leases the first queued item that `accept` takes to `actor_id`.
    pub fn lease_next(
        &mut self,
        actor_id: u64,
        now: Instant,
        accept: impl Fn(&WorkItem) -> bool,
    ) -> Option<LeasedTask> {
        if self.closed {
            return None;
        }
        let position = self.queue.iter().position(accept)?;
        let item = self.queue.remove(position)?;
        let task_id = self.next_task_id;
        self.next_task_id += 1;
        self.leases.insert(
            task_id,
            Lease {
                actor_id,
                item: item.clone(),
                expires: now + self.lease,
                batches: HashMap::new(),
            },
        );
        Some(LeasedTask {
            task_id,
            item,
            lease: self.lease,
        })
    }

    /// Extends every lease held by `actor_id`.
    pub fn heartbeat(&mut self, actor_id: u64, now: Instant) {
        for lease in self.leases.values_mut().filter(|l| l.actor_id == actor_id) {
            lease.expires = now + self.lease;
        }
    }

    /// Abandons every lease that expired before `now`; their work goes back to the front of the
    /// queue. Returns the abandoned task ids.
    pub fn expire(&mut self, now: Instant) -> Vec<u64> {
        let mut expired: Vec<u64> = self
            .leases
            .iter()
            .filter(|(_, l)| l.expires <= now)
            .map(|(id, _)| *id)
            .collect();
        expired.sort_unstable();
        for id in expired.iter().rev() {
            if let Some(lease) = self.leases.remove(id) {
                self.queue.push_front(lease.item);
                self.reissued += 1;
            }
        }
        expired
    }

    /// Abandons every lease of an actor that is known to be gone (e.g. it registered again).
    pub fn release_actor(&mut self, actor_id: u64) -> usize {
        let ids: Vec<u64> = self
            .leases
            .iter()
            .filter(|(_, l)| l.actor_id == actor_id)
            .map(|(id, _)| *id)
            .collect();
        for id in &ids {
            if let Some(lease) = self.leases.remove(id) {
                self.queue.push_front(lease.item);
                self.reissued += 1;
            }
        }
        ids.len()
    }

    /// Stores a (validated) batch for its task.
    pub fn stage(
        &mut self,
        header: BatchHeader,
        transitions: Transitions,
        now: Instant,
    ) -> Result<StageOutcome, TaskError> {
        if self.completed.contains(&header.task_id) {
            return Ok(StageOutcome::Duplicate);
        }
        let lease = self
            .leases
            .get_mut(&header.task_id)
            .filter(|l| l.actor_id == header.actor_id)
            .ok_or(TaskError::NotLeased {
                task_id: header.task_id,
                actor_id: header.actor_id,
            })?;
        let dims = (self.dims.observation_dim, self.dims.action_dim);
        if (transitions.obs_dim, transitions.act_dim) != dims {
            return Err(TaskError::Dims {
                task_id: header.task_id,
                source: TransitionsError::Dims {
                    got_obs: transitions.obs_dim,
                    got_act: transitions.act_dim,
                    want_obs: dims.0,
                    want_act: dims.1,
                },
            });
        }
        if header.agent != lease.item.agent.index {
            return Err(TaskError::WrongAgent {
                task_id: header.task_id,
                task_agent: lease.item.agent.index,
                batch_agent: header.agent,
            });
        }
        lease.expires = now + self.lease;
        if lease.batches.contains_key(&header.sequence) {
            return Ok(StageOutcome::Duplicate);
        }
        let staged = StagedBatch {
            policy_version: header.policy_version,
            transitions,
        };
        lease.batches.insert(header.sequence, staged);
        Ok(StageOutcome::Accepted)
    }

    /// Whether a task has already completed (a repeated report is then a no-op).
    pub fn is_completed(&self, task_id: u64) -> bool {
        self.completed.contains(&task_id)
    }

    /// Closes a task whose actor reports `batches_sent` batches; all of sequences
    /// `0..batches_sent` must have arrived.
    pub fn complete(
        &mut self,
        actor_id: u64,
        task_id: u64,
        batches_sent: u32,
    ) -> Result<CompletedTask, TaskError> {
        if self.closed {
            return Err(TaskError::Closed { task_id });
        }
        let lease = self
            .leases
            .get(&task_id)
            .filter(|l| l.actor_id == actor_id)
            .ok_or(TaskError::NotLeased { task_id, actor_id })?;
        let received = lease.batches.len() as u32;
        if received != batches_sent || !(0..batches_sent).all(|s| lease.batches.contains_key(&s)) {
            return Err(TaskError::MissingBatches {
                task_id,
                reported: batches_sent,
                received,
            });
        }
        let mut lease = self.leases.remove(&task_id).expect("lease checked above");
        self.completed.insert(task_id);
        let rows = lease.batches.values().map(|b| b.transitions.len()).sum();
        let (obs_dim, act_dim) = (self.dims.observation_dim, self.dims.action_dim);
        let mut transitions = Transitions::with_capacity(obs_dim, act_dim, rows);
        let mut batch_versions = Vec::with_capacity(batches_sent as usize);
        for sequence in 0..batches_sent {
            let batch = lease
                .batches
                .remove(&sequence)
                .expect("sequence checked above");
            let count = batch.transitions.len() as u32;
            batch_versions.push((batch.policy_version, count));
            transitions
                .append(&batch.transitions)
                .expect("dimensions checked when staged");
        }
        Ok(CompletedTask {
            task_id,
            actor_id,
            item: lease.item,
            transitions,
            batch_versions,
        })
    }
}

#[cfg(test)]
mod tests;
