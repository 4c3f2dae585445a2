//! What can go wrong in a call to the environment service, and the gRPC status each fault is
//! answered with (the contract in `proto/windfarm/v1/env.proto`).

use tonic::{Code, Status};

/// A refused or failed call; the message names the field or the environment at fault.
#[derive(Debug, thiserror::Error)]
pub enum EnvServiceError {
    /// A field of the request is malformed by itself (INVALID_ARGUMENT).
    #[error("{field}: {reason}")]
    InvalidField {
        /// The field, e.g. `actions[5]` or `resets[1].options.box`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The environment configuration could not be used (INVALID_ARGUMENT).
    #[error("env_config_toml: {0}")]
    Config(#[from] common::env_config::ConfigError),
    /// No open environment has this id (NOT_FOUND).
    #[error("environment {env_id} is not open (never created, closed, or idle past the service's idle limit)")]
    UnknownEnv {
        /// The id asked for.
        env_id: u64,
    },
    /// The environment has no running episode (FAILED_PRECONDITION).
    #[error("environment {env_id} has no episode: call Reset first")]
    NotInEpisode {
        /// The environment.
        env_id: u64,
    },
    /// The environment's episode reached its length (FAILED_PRECONDITION).
    #[error(
        "environment {env_id}: the episode ended after {steps} steps (truncated): call Reset first"
    )]
    EpisodeOver {
        /// The environment.
        env_id: u64,
        /// The episode's length in agent steps.
        steps: usize,
    },
    /// The client speaks another protocol version (FAILED_PRECONDITION).
    #[error("protocol_version is {got} but this service speaks {expected}")]
    Protocol {
        /// The client's version.
        got: u32,
        /// The service's version.
        expected: u32,
    },
    /// Opening more environments would pass the service's limit (RESOURCE_EXHAUSTED).
    #[error(
        "count {asked}: {open} of at most {max} environments are open (`--envs`); close some first"
    )]
    Capacity {
        /// Environments asked for.
        asked: usize,
        /// Environments open now.
        open: usize,
        /// The limit.
        max: usize,
    },
    /// The simulation itself failed (INTERNAL).
    #[error("environment {env_id}: {message}")]
    Simulation {
        /// The environment.
        env_id: u64,
        /// The simulation's error, with its causes.
        message: String,
    },
}

impl EnvServiceError {
    /// An [`EnvServiceError::InvalidField`].
    pub fn field(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidField {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// The gRPC status code of this fault.
    pub fn code(&self) -> Code {
        match self {
            Self::InvalidField { .. } | Self::Config(_) => Code::InvalidArgument,
            Self::UnknownEnv { .. } => Code::NotFound,
            Self::NotInEpisode { .. } | Self::EpisodeOver { .. } | Self::Protocol { .. } => {
                Code::FailedPrecondition
            }
            Self::Capacity { .. } => Code::ResourceExhausted,
            Self::Simulation { .. } => Code::Internal,
        }
    }
}

impl From<EnvServiceError> for Status {
    fn from(error: EnvServiceError) -> Self {
        Status::new(error.code(), error.to_string())
    }
}
