//! The service side of the learner: the `windfarm.v1.Learner` gRPC handlers and what they share.
//!
//! * this module: [`LearnerService`], the handlers;
//! * [`state`]: the state handlers and the orchestrator share; [`validation`]: input checks;
//! * [`state::RunEvent`]: what handlers tell the orchestrator, over one channel;
//! * [`task_board`]: work items, leases and staged transitions; [`registry`]: the actors;
//! * [`weights`]: the policy broadcast; [`inference`]: remote `Act`;
//! * [`rate_limiter`]: updates per inserted transition; [`counters`]: progress counters (`Status`);
//! * [`server`]: binding, TLS, serving and graceful shutdown; [`startup`]: [`start`], the one way
//!   to start it all ([`Handle`] stops it);
//! * [`metrics`]: the Prometheus metrics; [`metrics_server`]: their HTTP endpoint.
//!
//! Handlers are thin: they validate ([`validation`]), then act on the [`state::SharedState`] that
//! the orchestrator also holds, and report what happened as [`state::RunEvent`]s. They never
//! decide what work exists: an actor that finds nothing queued for it is reported to the
//! orchestrator (`WorkWanted`), which may queue an episode for it; the handler waits briefly for
//! that before answering `Wait`. Nothing a handler refuses changes the state, and nothing is
//! inserted into the learner's buffers before its task completes (see
//! [`crate::service::task_board`]).

pub mod counters;
pub mod inference;
pub mod metrics;
pub mod metrics_server;
pub mod rate_limiter;
pub mod registry;
pub mod server;
pub mod startup;
pub mod state;
pub mod task_board;
pub mod validation;
pub mod weights;

pub use startup::{start, Handle, ServiceOptions};

use std::pin::Pin;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::controller::{capable_controllers, evaluated_controller};
use common::proto::learner_server::Learner;
use common::proto::{
    next_task_reply, task, ActReply, ActRequest, EpisodeAck, EpisodeReport, GetWeightsRequest,
    NextTaskReply, NextTaskRequest, PolicyWeights, PushSummary, RegisterReply, RegisterRequest,
    Shutdown, StatusReply, StatusRequest, TransitionBatch, Wait, WatchWeightsRequest,
};
use common::transitions::Transitions;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status, Streaming};

use crate::service::inference::RemotePolicy;
use crate::service::state::RunEvent;
use crate::service::task_board::{LeasedTask, StageOutcome, TaskError, WorkItem};
use state::SharedState;

/// The protocol version this learner speaks (`RegisterRequest.protocol_version`).
pub const PROTOCOL_VERSION: u32 = 1;

/// Seconds an actor is asked to wait when there is no work for it.
const WAIT_RETRY_S: f64 = 0.2;

/// How long `NextTask` waits for the orchestrator to queue work after asking it for some.
const ASK_WAIT: Duration = Duration::from_millis(100);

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

    /// Agent `agent`'s lane, or INVALID_ARGUMENT naming the agents there are.
    fn lane(&self, agent: u32) -> Result<&state::AgentLane, Status> {
        self.state.agent(agent).ok_or_else(|| {
            Status::invalid_argument(format!(
                "agent {agent} does not exist: the learner trains {} agent(s)",
                self.state.agents.len()
            ))
        })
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
    match error {
        TaskError::Closed { .. } => Status::unavailable(error.to_string()),
        _ => Status::failed_precondition(error.to_string()),
    }
}

fn wait_reply(reason: &str) -> NextTaskReply {
    NextTaskReply {
        reply: Some(next_task_reply::Reply::Wait(Wait {
            retry_after_s: WAIT_RETRY_S,
            reason: reason.into(),
        })),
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
        let actor_id = self
            .state
            .register(request.actor_name.clone(), capabilities);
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
        if self.state.board().is_closed() {
            return Ok(Response::new(wait_reply("the learner is stopping")));
        }
        let capabilities = self
            .state
            .registry()
            .touch(request.actor_id, Instant::now())
            .map(|info| info.capabilities.clone())
            .ok_or_else(|| Status::failed_precondition("actor timed out; register again"))?;
        let held_version = request.policy_version;
        let accepts = |item: &WorkItem| match &item.work {
            task::Work::CollectExpert(_) => capabilities.can_collect_expert,
            // A deterministic run's episode names its version: only an actor that runs the
            // policy itself can run that one (`Act` answers with the newest).
            task::Work::CollectTraining(training) => {
                held_version >= training.min_policy_version
                    && (training.policy_version == 0 || capabilities.runs_policy)
            }
            // A labelling episode names its version and needs the expert beside the policy.
            task::Work::CollectLabels(_) => {
                capabilities.can_collect_expert && capabilities.runs_policy
            }
            task::Work::Evaluate(evaluate) => evaluated_controller(evaluate)
                .is_ok_and(|c| capable_controllers(&capabilities).contains(&c)),
        };
        let lease = || -> Option<LeasedTask> {
            self.state
                .board()
                .lease_next(request.actor_id, Instant::now(), accepts)
        };
        let mut leased = lease();
        if leased.is_none() {
            // Nothing queued for this actor: ask the orchestrator, and give it a moment to answer.
            let added = self.state.work_added().notified();
            tokio::pin!(added);
            added.as_mut().enable();
            self.state.send_event(RunEvent::WorkWanted {
                actor_id: request.actor_id,
                policy_version: held_version,
            });
            if tokio::time::timeout(ASK_WAIT, added).await.is_ok() {
                leased = lease();
            }
        }
        match leased {
            Some(task) => reply(next_task_reply::Reply::Task(task.to_wire())),
            None => Ok(Response::new(wait_reply("no work for this actor now"))),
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
        let committed = self.state.commit(report).map_err(task_error)?;
        Ok(Response::new(EpisodeAck {
            transitions_committed: committed,
        }))
    }

    type WatchWeightsStream = WeightsStream;

    async fn watch_weights(
        &self,
        _request: Request<WatchWeightsRequest>,
    ) -> Result<Response<Self::WatchWeightsStream>, Status> {
        // Every agent's stream, merged: each agent's newest version at once, then its later ones.
        let mut agents = tokio_stream::StreamMap::new();
        for (index, lane) in self.state.agents.iter().enumerate() {
            let stream = tokio_stream::wrappers::WatchStream::new(lane.weights.subscribe());
            agents.insert(index, stream);
        }
        let updates =
            agents.filter_map(|(_, weights)| weights.map(|w| Ok(PolicyWeights::clone(&w))));
        Ok(Response::new(Box::pin(updates)))
    }

    async fn get_weights(
        &self,
        request: Request<GetWeightsRequest>,
    ) -> Result<Response<PolicyWeights>, Status> {
        let request = request.into_inner();
        self.known_actor(request.actor_id)?;
        let lane = self.lane(request.agent)?;
        let weights = lane.weights.version_of(request.version).ok_or_else(|| {
            Status::not_found(format!(
                "policy version {} of agent {} is not kept (the newest is {})",
                request.version,
                request.agent,
                lane.weights.version()
            ))
        })?;
        Ok(Response::new(PolicyWeights::clone(&weights)))
    }

    async fn act(&self, request: Request<ActRequest>) -> Result<Response<ActReply>, Status> {
        let request = request.into_inner();
        self.known_actor(request.actor_id)?;
        validation::check_act(&request, self.state.run.dims)?;
        let lane = self.lane(request.agent)?;
        let weights = lane.weights.current().ok_or_else(|| {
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
        reply.policy_version = self.state.policy_version();
        reply.env_steps = self.state.env_steps();
        reply.agents = self.state.agents.len() as u32;
        Ok(Response::new(reply))
    }
}
