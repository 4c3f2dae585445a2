//! The actor's link to the learner: registration with exponential backoff, and the weights
//! follower that keeps the newest broadcast policy at hand.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use common::auth::BearerToken;
use common::env_config::EnvConfig;
use common::policy::{decode_weights, MlpPolicy};
use common::proto::learner_client::LearnerClient;
use common::proto::{
    Capabilities, PolicyWeights, RegisterRequest, StatusRequest, WatchWeightsRequest,
};
use common::shutdown::Shutdown;
use tokio_stream::StreamExt;

use super::policy_set::SharedPolicy;
use tonic::codegen::InterceptedService;
use tonic::transport::{Channel, Endpoint};

/// The learner's protocol version this actor speaks.
pub const PROTOCOL_VERSION: u32 = 1;

/// First and largest pause between reconnection attempts.
const BACKOFF_START: Duration = Duration::from_millis(100);
const BACKOFF_MAX: Duration = Duration::from_secs(5);

/// How long a connection attempt may take, and the keep-alive ping interval and timeout.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);
const KEEP_ALIVE: Duration = Duration::from_secs(5);

/// Exponential backoff: 0.1 s, 0.2 s, 0.4 s, … up to 5 s.
#[derive(Debug)]
pub struct Backoff {
    next: Duration,
}

impl Default for Backoff {
    fn default() -> Self {
        Self {
            next: BACKOFF_START,
        }
    }
}

impl Backoff {
    /// The pause before the next attempt; doubles each call up to the maximum.
    pub fn next_delay(&mut self) -> Duration {
        let delay = self.next;
        self.next = (self.next * 2).min(BACKOFF_MAX);
        delay
    }
}

/// What registration gave this actor.
#[derive(Debug, Clone)]
pub struct Session {
    /// gRPC client (cheap to clone: one HTTP/2 connection), sending the bearer token if any.
    pub client: Client,
    /// Id assigned by the learner.
    pub actor_id: u64,
    /// The run's environment.
    pub env_config: EnvConfig,
    /// The run seed.
    pub run_seed: u64,
    /// How long the learner keeps a task leased without a sign of life.
    pub lease: Duration,
}

/// A learner client that adds the `WINDFARM_TOKEN` bearer token to every call.
pub type Client = LearnerClient<InterceptedService<Channel, BearerToken>>;

/// Where the learner is and how to reach it: `--learner URL` and `--tls-ca FILE`.
#[derive(Debug, Clone, clap::Args)]
pub struct LearnerAddress {
    /// The learner's gRPC endpoint.
    #[arg(
        long,
        env = "WINDFARM_LEARNER",
        default_value = "http://127.0.0.1:50051"
    )]
    pub learner: String,
    /// PEM file of the CA that signed the learner's TLS certificate: talk TLS to it (an
    /// `http://` address is dialled as `https://`). Without it, plaintext.
    #[arg(long, env = common::tls::TLS_CA_ENV)]
    pub tls_ca: Option<PathBuf>,
}

/// Why [`connect`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    /// `WINDFARM_TOKEN` is not a valid token, or the TLS set-up cannot be built.
    #[error("{0}")]
    Setup(String),
    /// The TLS handshake failed in a way a retry cannot mend (a certificate the CA did not sign, a
    /// name it does not cover).
    #[error("TLS handshake with {endpoint} failed: {reason} (is --tls-ca the CA that signed the learner's certificate, and does the certificate name this host?)")]
    Tls {
        /// The address dialled.
        endpoint: String,
        /// rustls's reason.
        reason: String,
    },
    /// The learner could not be reached.
    #[error("{0}")]
    Transport(String),
}

/// Connects to the learner at `address` (over TLS when it names a CA) with the bearer token of
/// `WINDFARM_TOKEN` (if set).
pub async fn connect(address: &LearnerAddress) -> Result<Client, ConnectError> {
    let setup = |e: &dyn std::fmt::Display| ConnectError::Setup(e.to_string());
    let token = BearerToken::from_env().map_err(|e| setup(&e))?;
    let tls = address
        .tls_ca
        .as_deref()
        .map(common::tls::client_config)
        .transpose()
        .map_err(|e| setup(&e))?;
    let url = common::tls::endpoint_url(&address.learner, tls.is_some()).map_err(|e| setup(&e))?;
    // Keep-alive pings find a connection whose packets vanish (a cut network, a learner moved
    // to another address) within seconds; the calls on it fail and the worker registers again.
    let mut endpoint = Endpoint::from_shared(url.clone())
        .map_err(|e| ConnectError::Setup(format!("{url}: {e}")))?
        .connect_timeout(CONNECT_TIMEOUT)
        .http2_keep_alive_interval(KEEP_ALIVE)
        .keep_alive_timeout(KEEP_ALIVE)
        .keep_alive_while_idle(true);
    if let Some(tls) = tls {
        endpoint = endpoint
            .tls_config(tls)
            .map_err(|e| ConnectError::Setup(format!("{url}: {}", common::tls::error_chain(&e))))?;
    }
    let channel =
        endpoint
            .connect()
            .await
            .map_err(|e| match common::tls::handshake_failure(&e) {
                Some(reason) => ConnectError::Tls {
                    endpoint: url.clone(),
                    reason: reason.to_string(),
                },
                None => ConnectError::Transport(format!("{url}: {}", common::tls::error_chain(&e))),
            })?;
    Ok(LearnerClient::with_interceptor(channel, token))
}

/// A hint for a failed call over plaintext: a learner serving TLS drops a plaintext connection
/// at its first bytes, which the client sees only as a broken transport.
pub fn plaintext_hint(address: &LearnerAddress, status: &tonic::Status) -> &'static str {
    let transport = matches!(
        status.code(),
        tonic::Code::Unavailable | tonic::Code::Unknown | tonic::Code::Internal
    );
    if transport && address.tls_ca.is_none() {
        " (if the learner serves TLS, pass --tls-ca with its CA)"
    } else {
        ""
    }
}

/// Sleeps for `duration`, or less if a stop is requested meanwhile.
pub async fn pause(duration: Duration, stop: &Shutdown) {
    tokio::select! {
        () = tokio::time::sleep(duration) => {}
        () = stop.requested() => {}
    }
}

/// Connects and registers, retrying with exponential backoff while the learner is unreachable.
/// Returns `None` if `stop` is raised first.
pub async fn register(
    endpoint: &LearnerAddress,
    name: &str,
    capabilities: &Capabilities,
    stop: &Shutdown,
) -> anyhow::Result<Option<Session>> {
    let mut backoff = Backoff::default();
    loop {
        if stop.is_requested() {
            return Ok(None);
        }
        match try_register(endpoint, name, capabilities).await {
            Ok(session) => return Ok(Some(session)),
            Err(RegisterError::Refused(status)) => {
                anyhow::bail!("the learner refused registration: {}", status.message())
            }
            Err(RegisterError::Fatal(reason)) => {
                anyhow::bail!("cannot register with the learner: {reason}")
            }
            Err(RegisterError::Unreachable(reason)) => {
                let delay = backoff.next_delay();
                tracing::warn!(endpoint = %endpoint.learner, %reason, retry_in_s = delay.as_secs_f64(), "learner unreachable");
                pause(delay, stop).await;
            }
        }
    }
}

enum RegisterError {
    Unreachable(String),
    Refused(tonic::Status),
    /// A set-up or TLS failure that a retry cannot mend.
    Fatal(String),
}

async fn try_register(
    endpoint: &LearnerAddress,
    name: &str,
    capabilities: &Capabilities,
) -> Result<Session, RegisterError> {
    let mut client = connect(endpoint).await.map_err(|e| match e {
        ConnectError::Transport(reason) => RegisterError::Unreachable(reason),
        fatal => RegisterError::Fatal(fatal.to_string()),
    })?;
    let reply =
        client
            .register(RegisterRequest {
                actor_name: name.to_string(),
                protocol_version: PROTOCOL_VERSION,
                capabilities: Some(capabilities.clone()),
            })
            .await
            .map_err(|status| match status.code() {
                tonic::Code::Unavailable | tonic::Code::Unknown => RegisterError::Unreachable(
                    format!("{}{}", status.message(), plaintext_hint(endpoint, &status)),
                ),
                _ => RegisterError::Refused(status),
            })?
            .into_inner();
    let env_config =
        EnvConfig::from_toml_str(&reply.env_config_toml, "the learner's env config")
            .map_err(|e| RegisterError::Refused(tonic::Status::invalid_argument(e.to_string())))?;
    if env_config.observation_dim() != reply.observation_dim as usize
        || env_config.action_dim() != reply.action_dim as usize
    {
        return Err(RegisterError::Refused(tonic::Status::failed_precondition(
            format!(
                "the learner announces dims {}/{} but its env config gives {}/{}",
                reply.observation_dim,
                reply.action_dim,
                env_config.observation_dim(),
                env_config.action_dim()
            ),
        )));
    }
    tracing::info!(actor_id = reply.actor_id, run = %reply.run_name, "registered");
    Ok(Session {
        client,
        actor_id: reply.actor_id,
        env_config,
        run_seed: reply.run_seed,
        lease: Duration::from_secs_f64(reply.lease_duration_s.max(0.1)),
    })
}

/// Sends a heartbeat (`Status` with the actor id) every `period` until `stop` is raised, so that the
/// learner keeps this actor's leases alive while an episode runs.
pub async fn heartbeat(session: Session, period: Duration, stop: Arc<AtomicBool>) {
    let mut client = session.client.clone();
    while !stop.load(Ordering::Relaxed) {
        tokio::time::sleep(period).await;
        let request = StatusRequest {
            actor_id: session.actor_id,
        };
        if let Err(status) = client.status(request).await {
            tracing::debug!(message = status.message(), "heartbeat failed");
        }
    }
}

/// The network in a `PolicyWeights` message.
pub fn network_of(weights: &PolicyWeights) -> Result<MlpPolicy, common::policy::PolicyError> {
    decode_weights(&weights.weights, "broadcast weights").and_then(|t| MlpPolicy::from_tensors(&t))
}

/// Follows `WatchWeights` until `stop` is raised, re-subscribing with backoff when the stream breaks.
pub async fn follow_weights(session: Session, policy: SharedPolicy, stop: Arc<AtomicBool>) {
    let mut backoff = Backoff::default();
    while !stop.load(Ordering::Relaxed) {
        let mut client = session.client.clone();
        let request = WatchWeightsRequest {
            actor_id: session.actor_id,
        };
        match client.watch_weights(request).await {
            Ok(stream) => {
                backoff = Backoff::default();
                let mut stream = stream.into_inner();
                while let Some(message) = stream.next().await {
                    let Ok(weights) = message else { break };
                    match network_of(&weights) {
                        Ok(network) => policy.write().unwrap_or_else(|e| e.into_inner()).insert(
                            weights.agents,
                            weights.agent,
                            weights.version,
                            network,
                        ),
                        Err(reason) => {
                            tracing::error!(version = weights.version, agent = weights.agent, %reason, "bad weights")
                        }
                    }
                }
            }
            Err(status) => tracing::warn!(message = status.message(), "WatchWeights failed"),
        }
        tokio::time::sleep(backoff.next_delay()).await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_up_to_its_cap() {
        let mut backoff = Backoff::default();
        let delays: Vec<u128> = (0..8).map(|_| backoff.next_delay().as_millis()).collect();
        assert_eq!(delays, vec![100, 200, 400, 800, 1600, 3200, 5000, 5000]);
    }
}
