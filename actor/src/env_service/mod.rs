//! The environment service (`actor serve-env`): this crate's [`WindFarmEnv`](crate::env::WindFarmEnv)
//! over gRPC (`proto/windfarm/v1/env.proto`), so that any RL library, in any language, can drive it;
//! the `windfarm_gym` Python package in `python/` wraps it as a gymnasium environment.
//!
//! * [`registry`]: the open environments, their limit and idle reaper, and batch calls that lock
//!   several environments and step them in parallel.
//! * [`hosted`]: one environment with its episode seed and reference controller.
//! * [`validation`]: request checks and reset options turned into episode conditions.
//! * [`error`]: the faults and the gRPC status of each.
//! * [`server`]: binding and serving with the bearer-token check, until a shutdown signal.
//!
//! Handlers are thin: they check the request, then run the simulation on tokio's blocking pool so
//! that many clients are served at once while environments step.

pub mod error;
pub mod hosted;
pub mod registry;
pub mod server;
pub mod validation;

use std::sync::Arc;

use common::env_config::EnvConfig;
use common::proto::environment_server::Environment;
use common::proto::{
    CloseReply, CloseRequest, ControllerActionsReply, ControllerActionsRequest, CreateReply,
    CreateRequest, InfoReply, InfoRequest, ResetReply, ResetRequest, Spaces, StepReply,
    StepRequest,
};
use tonic::{Request, Response, Status};

use crate::env::controllers::ControllerKind;
use error::EnvServiceError;
use hosted::Outcome;
use registry::Registry;
use validation::{check_actions, check_spaces, check_unique_ids, episode_conditions};

/// The protocol version of the environment service (`CreateRequest.protocol_version`).
pub const PROTOCOL_VERSION: u32 = 1;

/// The `windfarm.v1.Environment` service.
#[derive(Debug, Clone)]
pub struct EnvService {
    registry: Arc<Registry>,
}

impl EnvService {
    /// A service over `registry`.
    pub fn new(registry: Arc<Registry>) -> Self {
        Self { registry }
    }

    /// Runs `job` on the blocking pool with the registry.
    async fn blocking<T: Send + 'static>(
        &self,
        job: impl FnOnce(&Registry) -> Result<T, EnvServiceError> + Send + 'static,
    ) -> Result<T, Status> {
        let registry = self.registry.clone();
        tokio::task::spawn_blocking(move || job(&registry))
            .await
            .map_err(|error| Status::internal(format!("environment worker failed: {error}")))?
            .map_err(Status::from)
    }
}

/// The spaces of environments of `config`.
fn spaces(config: &EnvConfig) -> Spaces {
    Spaces {
        observation_dim: config.observation_dim() as u32,
        observation_names: config.observation_names(),
        action_dim: config.action_dim() as u32,
        low: -1.0,
        high: 1.0,
        turbines: config.n_turbines() as u32,
        dt_env_s: config.timing.dt_env_s,
    }
}

#[tonic::async_trait]
impl Environment for EnvService {
    async fn create(
        &self,
        request: Request<CreateRequest>,
    ) -> Result<Response<CreateReply>, Status> {
        let request = request.into_inner();
        if request.protocol_version != PROTOCOL_VERSION {
            return Err(EnvServiceError::Protocol {
                got: request.protocol_version,
                expected: PROTOCOL_VERSION,
            }
            .into());
        }
        let config = match request.env_config_toml.trim() {
            "" => EnvConfig::default(),
            text => {
                EnvConfig::from_toml_str(text, "env_config_toml").map_err(EnvServiceError::from)?
            }
        };
        let count = request.count.max(1) as usize;
        let reply_config = config.clone();
        let env_ids = self
            .blocking(move |registry| registry.create(&config, count))
            .await?;
        tracing::info!(?env_ids, "environments opened");
        Ok(Response::new(CreateReply {
            env_ids,
            spaces: Some(spaces(&reply_config)),
            env_config_toml: reply_config.to_toml_string(),
            protocol_version: PROTOCOL_VERSION,
        }))
    }

    async fn reset(&self, request: Request<ResetRequest>) -> Result<Response<ResetReply>, Status> {
        let resets = request.into_inner().resets;
        let ids: Vec<u64> = resets.iter().map(|r| r.env_id).collect();
        check_unique_ids(&ids, "resets.env_id")?;
        let (outcomes, conditions) = self
            .blocking(move |registry| {
                let first_dims = std::sync::OnceLock::new();
                let done = registry.batch(
                    &ids,
                    |hosted, i| {
                        let config = hosted.env().config();
                        let (act, obs) = *first_dims
                            .get_or_init(|| (config.action_dim(), config.observation_dim()));
                        check_spaces(config, ids[i], act, obs)?;
                        let reset = &resets[i];
                        let field = format!("resets[{i}].options");
                        let conditions =
                            episode_conditions(config, reset.seed, reset.options.as_ref(), &field)?;
                        Ok((reset.seed, conditions))
                    },
                    |hosted, (seed, conditions)| {
                        let outcome = hosted.reset(seed, &conditions)?;
                        Ok((outcome, hosted.conditions()))
                    },
                )?;
                Ok(done.into_iter().unzip::<_, _, Vec<Outcome>, Vec<_>>())
            })
            .await?;
        let (observation_dim, observations, _, _, infos) = flatten(outcomes);
        Ok(Response::new(ResetReply {
            observation_dim,
            observations,
            infos,
            conditions,
        }))
    }

    async fn step(&self, request: Request<StepRequest>) -> Result<Response<StepReply>, Status> {
        let StepRequest {
            env_ids,
            action_dim,
            actions,
        } = request.into_inner();
        check_unique_ids(&env_ids, "env_ids")?;
        let action_dim = action_dim as usize;
        check_actions(&actions, action_dim, env_ids.len())?;
        let outcomes = self
            .blocking(move |registry| {
                let first_obs_dim = std::sync::OnceLock::new();
                registry.batch(
                    &env_ids,
                    |hosted, i| {
                        let config = hosted.env().config();
                        let obs_dim = *first_obs_dim.get_or_init(|| config.observation_dim());
                        check_spaces(config, env_ids[i], action_dim, obs_dim)?;
                        hosted.check_can_step()?;
                        Ok(&actions[i * action_dim..(i + 1) * action_dim])
                    },
                    |hosted, action| hosted.step(action),
                )
            })
            .await?;
        let (observation_dim, observations, rewards, truncated, infos) = flatten(outcomes);
        Ok(Response::new(StepReply {
            observation_dim,
            observations,
            rewards,
            truncated,
            infos,
        }))
    }

    async fn controller_actions(
        &self,
        request: Request<ControllerActionsRequest>,
    ) -> Result<Response<ControllerActionsReply>, Status> {
        let ControllerActionsRequest {
            env_ids,
            controller,
        } = request.into_inner();
        let kind = ControllerKind::from_proto(controller)
            .map_err(|error| EnvServiceError::field("controller", error.to_string()))?
            .ok_or_else(|| EnvServiceError::field("controller", "is unspecified"))?;
        if !ControllerKind::REFERENCES.contains(&kind) {
            return Err(hosted::not_a_reference(kind).into());
        }
        check_unique_ids(&env_ids, "env_ids")?;
        let (action_dim, actions) = self
            .blocking(move |registry| {
                let first_dim = std::sync::OnceLock::new();
                let actions = registry.batch(
                    &env_ids,
                    |hosted, i| {
                        let config = hosted.env().config();
                        let dim = *first_dim.get_or_init(|| config.action_dim());
                        check_spaces(config, env_ids[i], dim, config.observation_dim())?;
                        hosted.check_can_step()
                    },
                    |hosted, ()| {
                        let mut action = vec![0.0; hosted.env().config().action_dim()];
                        hosted.controller_action(kind, &mut action)?;
                        Ok(action)
                    },
                )?;
                Ok((first_dim.get().copied().unwrap_or(0), actions.concat()))
            })
            .await?;
        Ok(Response::new(ControllerActionsReply {
            action_dim: action_dim as u32,
            actions,
        }))
    }

    async fn close(&self, request: Request<CloseRequest>) -> Result<Response<CloseReply>, Status> {
        let env_ids = request.into_inner().env_ids;
        check_unique_ids(&env_ids, "env_ids")?;
        let closed = self.registry.close(&env_ids)?;
        tracing::info!(?env_ids, "environments closed");
        Ok(Response::new(CloseReply {
            closed: closed as u32,
        }))
    }

    async fn info(&self, _request: Request<InfoRequest>) -> Result<Response<InfoReply>, Status> {
        let limits = self.registry.limits();
        Ok(Response::new(InfoReply {
            version: env!("CARGO_PKG_VERSION").to_string(),
            protocol_version: PROTOCOL_VERSION,
            environments_open: self.registry.open() as u32,
            max_environments: limits.max_envs as u32,
            library_seed: self.registry.library_seed(),
            idle_close_s: limits.idle_close.as_secs_f64(),
        }))
    }
}

/// The reply columns of per-environment outcomes: observation length, observations, rewards,
/// truncation flags and infos.
fn flatten(
    outcomes: Vec<Outcome>,
) -> (
    u32,
    Vec<f32>,
    Vec<f64>,
    Vec<bool>,
    Vec<common::proto::StepInfo>,
) {
    let observation_dim = outcomes.first().map_or(0, |o| o.obs.len() as u32);
    let mut observations = Vec::with_capacity(outcomes.len() * observation_dim as usize);
    let mut rewards = Vec::with_capacity(outcomes.len());
    let mut truncated = Vec::with_capacity(outcomes.len());
    let mut infos = Vec::with_capacity(outcomes.len());
    for outcome in outcomes {
        observations.extend_from_slice(&outcome.obs);
        rewards.push(outcome.reward);
        truncated.push(outcome.truncated);
        infos.push(outcome.info);
    }
    (observation_dim, observations, rewards, truncated, infos)
}
