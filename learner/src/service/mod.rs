//! The service side of the learner: the `windfarm.v1.Learner` gRPC handlers and what they share.
//!
//! * this module: [`LearnerService`], the handlers;
//! * [`state`]: the state handlers and the orchestrator share; [`validation`]: input checks;
//! * [`task_board`]: work items, leases and staged transitions; [`registry`]: the actors;
//! * [`weights`]: the policy broadcast; [`inference`]: remote `Act`;
//! * [`rate_limiter`]: updates per inserted transition; [`counters`]: progress counters (`Status`);
//! * [`server`]: binding, serving and graceful shutdown.
//!
//! Handlers are thin: they validate ([`validation`]), then act on the [`state::SharedState`] that
//! the orchestrator also holds. Nothing a handler refuses changes the state, and nothing is inserted
//! into the learner's buffers before its task completes (see [`crate::service::task_board`]).

pub mod counters;
pub mod inference;
pub mod rate_limiter;
pub mod registry;
pub mod server;
pub mod state;
pub mod task_board;
pub mod validation;
pub mod weights;

use std::pin::Pin;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Instant;

use common::controller::{capable_controllers, evaluate_task};
use common::proto::learner_server::Learner;
use common::proto::{
    next_task_reply, task, ActReply, ActRequest, CollectExpert, CollectTraining, EpisodeAck,
    EpisodeReport, NextTaskReply, NextTaskRequest, PolicyWeights, PushSummary, RegisterReply,
    RegisterRequest, Shutdown, StatusReply, StatusRequest, Task, TransitionBatch, Wait,
    WatchWeightsRequest,
};
use common::transitions::Transitions;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status, Streaming};

use crate::service::inference::RemotePolicy;
use crate::service::task_board::{StageOutcome, TaskError, WorkItem, WorkKind};
use state::{CompletedEpisode, SharedState};

/// The protocol version this learner speaks (`RegisterRequest.protocol_version`).
pub const PROTOCOL_VERSION: u32 = 1;

/// Seconds an actor is asked to wait when there is no work for it.
const WAIT_RETRY_S: f64 = 0.2;

/// The service: a handle on the shared state plus the remote-inference cache.
#[derive(Clone)]
pub struct LearnerService {
    state: Arc<SharedState>,
    inference: Arc<RemotePolicy>,
}

impl LearnerService {
    /// A service over `state`.
    pub fn new(state: Arc<SharedState>) -> Self {
        Self {
            state,
            inference: Arc::new(RemotePolicy::default()),
        }
    }

    fn known_actor(&self, actor_id: u64) -> Result<(), Status> {
        let now = Instant::now();
        if self.state.registry().touch(actor_id, now).is_none() {
            return Err(Status::failed_precondition(format!(
                "actor {actor_id} is not registered (never registered, or silent past its lease); call Register"
            )));
        }
        self.state.board().heartbeat(actor_id, now);
        Ok(())
    }

    fn reject<T>(&self, status: Status) -> Result<T, Status> {
        self.state
            .counters
            .batches_rejected
            .fetch_add(1, Ordering::Relaxed);
        tracing::warn!(code = ?status.code(), message = status.message(), "batch refused");
        Err(status)
    }
}

fn task_error(error: TaskError) -> Status {
    Status::failed_precondition(error.to_string())
}

/// The task message of `item`; evaluation tasks sample the policy when `stochastic_evaluation`.
fn to_task(task_id: u64, item: &WorkItem, lease_s: f64, stochastic_evaluation: bool) -> Task {
    let work = match &item.kind {
        WorkKind::Expert => task::Work::CollectExpert(CollectExpert {}),
        WorkKind::Training { min_policy_version } => task::Work::CollectTraining(CollectTraining {
            min_policy_version: *min_policy_version,
        }),
        WorkKind::Evaluate {
            controller,
            case_index,
            policy_version,
            snapshot_step,
        } => task::Work::Evaluate(evaluate_task(
            *controller,
            *case_index,
            *policy_version,
            *snapshot_step,
            stochastic_evaluation,
        )),
    };
    Task {
        task_id,
        episode_seed: item.episode_seed,
        lease_s,
        work: Some(work),
    }
}

type WeightsStream = Pin<Box<dyn Stream<Item = Result<PolicyWeights, Status>> + Send>>;

#[tonic::async_trait]
impl Learner for LearnerService {
    async fn register(
        &self,
        request: Request<RegisterRequest>,
    ) -> Result<Response<RegisterReply>, Status> {
        let request = request.into_inner();
        if request.protocol_version != PROTOCOL_VERSION {
            return Err(Status::failed_precondition(format!(
                "protocol version {} is not supported; this learner speaks {PROTOCOL_VERSION}",
                request.protocol_version
            )));
        }
        let capabilities = request.capabilities.unwrap_or_default();
        if capabilities.environments == 0 {
            return Err(Status::invalid_argument(
                "capabilities.environments must be at least 1",
            ));
        }
        let run = &self.state.run;
        let actor_id = {
            let mut registry = self.state.registry();
            let id = registry.register(request.actor_name.clone(), capabilities, Instant::now());
            self.state
                .counters
                .actors_registered
                .store(registry.len() as u64, Ordering::Relaxed);
            id
        };
        tracing::info!(actor_id, name = %request.actor_name, "actor registered");
        Ok(Response::new(RegisterReply {
            actor_id,
            run_name: run.run_name.clone(),
            env_config_toml: run.env_config_toml.clone(),
            observation_dim: run.dims.observation_dim as u32,
            action_dim: run.dims.action_dim as u32,
            observation_names: run.observation_names.clone(),
            run_seed: run.run_seed,
            lease_duration_s: run.lease.as_secs_f64(),
            protocol_version: PROTOCOL_VERSION,
        }))
    }

    async fn next_task(
        &self,
        request: Request<NextTaskRequest>,
    ) -> Result<Response<NextTaskReply>, Status> {
        let request = request.into_inner();
        self.known_actor(request.actor_id)?;
        let reply = |r| Ok(Response::new(NextTaskReply { reply: Some(r) }));
        if self.state.is_finished() {
            self.state.deregister(request.actor_id);
            return reply(next_task_reply::Reply::Shutdown(Shutdown {
                reason: "run finished".into(),
            }));
        }
        let now = Instant::now();
        self.state.expire(now);
        let capabilities = self
            .state
            .registry()
            .touch(request.actor_id, now)
            .map(|info| info.capabilities.clone())
            .ok_or_else(|| Status::failed_precondition("actor timed out; register again"))?;
        let held_version = request.policy_version;
        let accepts = |item: &WorkItem| match &item.kind {
            WorkKind::Expert => capabilities.can_collect_expert,
            WorkKind::Training { min_policy_version } => held_version >= *min_policy_version,
            WorkKind::Evaluate { controller, .. } => {
                capable_controllers(&capabilities).contains(controller)
            }
        };
        let mut board = self.state.board();
        let mut leased = board.lease_next(request.actor_id, now, accepts);
        if leased.is_none() {
            if let Some(item) = self.state.generate_training_work(accepts) {
                board.push(item);
                leased = board.lease_next(request.actor_id, now, accepts);
            }
        }
        drop(board);
        match leased {
            Some(task) => reply(next_task_reply::Reply::Task(to_task(
                task.task_id,
                &task.item,
                task.lease.as_secs_f64(),
                self.state.run.stochastic_evaluation,
            ))),
            None => reply(next_task_reply::Reply::Wait(Wait {
                retry_after_s: WAIT_RETRY_S,
                reason: "no work for this actor now".into(),
            })),
        }
    }

    async fn push_transitions(
        &self,
        request: Request<Streaming<TransitionBatch>>,
    ) -> Result<Response<PushSummary>, Status> {
        let mut stream = request.into_inner();
        let mut summary = PushSummary::default();
        while let Some(batch) = stream.next().await {
            let batch = batch?;
            if let Err(status) = self.known_actor(batch.actor_id) {
                return self.reject(status);
            }
            if let Err(status) = validation::check_batch(&batch, self.state.run.dims) {
                return self.reject(status);
            }
            let count = u64::from(batch.count);
            let (header, transitions) = match Transitions::from_wire(batch) {
                Ok(converted) => converted,
                Err(error) => return self.reject(Status::invalid_argument(error.to_string())),
            };
            match self
                .state
                .board()
                .stage(header, transitions, Instant::now())
            {
                Ok(StageOutcome::Accepted) => {
                    summary.batches_accepted += 1;
                    summary.transitions_accepted += count;
                }
                Ok(StageOutcome::Duplicate) => summary.batches_duplicate += 1,
                Err(error) => return self.reject(task_error(error)),
            }
        }
        Ok(Response::new(summary))
    }

    async fn report_episode(
        &self,
        request: Request<EpisodeReport>,
    ) -> Result<Response<EpisodeAck>, Status> {
        let report = request.into_inner();
        self.known_actor(report.actor_id)?;
        validation::check_report(&report, self.state.run.dims)?;
        if self.state.board().is_completed(report.task_id) {
            // A retried report after a lost reply: idempotent, nothing is committed twice.
            return Ok(Response::new(EpisodeAck {
                transitions_committed: 0,
            }));
        }
        let completed =
            self.state
                .board()
                .complete(report.actor_id, report.task_id, report.batches_sent);
        let completed = completed.map_err(task_error)?;
        let committed = completed.transitions.len() as u64;
        let collects = matches!(
            completed.item.kind,
            WorkKind::Expert | WorkKind::Training { .. }
        );
        if collects && committed != u64::from(report.steps) {
            tracing::warn!(
                task_id = report.task_id,
                steps = report.steps,
                committed,
                "episode report's step count differs from its transitions"
            );
        }
        let counters = &self.state.counters;
        counters.episodes_completed.fetch_add(1, Ordering::Relaxed);
        counters
            .transitions_received
            .fetch_add(committed, Ordering::Relaxed);
        if matches!(completed.item.kind, WorkKind::Training { .. }) {
            // Counted here, at commit, not when the orchestrator gets to it: the rate limiter and
            // the step budget must see every committed step at once, or fast actors overshoot.
            self.state.limiter.record_inserts(committed);
            let learner_version = self.state.weights.version();
            for (version, count) in &completed.batch_versions {
                counters
                    .record_staleness(learner_version.saturating_sub(*version), u64::from(*count));
            }
        }
        self.state.deliver(CompletedEpisode {
            task: completed,
            report,
        });
        Ok(Response::new(EpisodeAck {
            transitions_committed: committed,
        }))
    }

    type WatchWeightsStream = WeightsStream;

    async fn watch_weights(
        &self,
        _request: Request<WatchWeightsRequest>,
    ) -> Result<Response<Self::WatchWeightsStream>, Status> {
        let updates = tokio_stream::wrappers::WatchStream::new(self.state.weights.subscribe())
            .filter_map(|weights| weights.map(|w| Ok(PolicyWeights::clone(&w))));
        Ok(Response::new(Box::pin(updates)))
    }

    async fn act(&self, request: Request<ActRequest>) -> Result<Response<ActReply>, Status> {
        let request = request.into_inner();
        self.known_actor(request.actor_id)?;
        validation::check_act(&request, self.state.run.dims)?;
        let weights = self.state.weights.current().ok_or_else(|| {
            Status::failed_precondition(
                "no policy has been published yet (pretraining not finished)",
            )
        })?;
        let (version, action_dim, actions) = self.inference.act(&weights, &request)?;
        Ok(Response::new(ActReply {
            policy_version: version,
            action_dim,
            actions,
        }))
    }

    async fn status(
        &self,
        request: Request<StatusRequest>,
    ) -> Result<Response<StatusReply>, Status> {
        let actor_id = request.into_inner().actor_id;
        if actor_id != 0 {
            // A heartbeat: keeps the actor's leases alive during long episodes.
            self.known_actor(actor_id)?;
        }
        let mut reply = self.state.counters.status();
        reply.policy_version = self.state.weights.version();
        reply.env_steps = self.state.limiter.inserted();
        Ok(Response::new(reply))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluation_tasks_carry_the_stochastic_setting_both_ways() {
        let item = WorkItem {
            kind: WorkKind::Evaluate {
                controller: common::controller::ControllerKind::Policy,
                case_index: 3,
                policy_version: 2,
                snapshot_step: 100,
            },
            episode_seed: 9,
        };
        for stochastic in [true, false] {
            let task = to_task(1, &item, 5.0, stochastic);
            match task.work {
                Some(task::Work::Evaluate(e)) => {
                    assert_eq!((e.stochastic, e.case_index), (stochastic, 3));
                }
                other => panic!("not an evaluation task: {other:?}"),
            }
        }
    }
}
