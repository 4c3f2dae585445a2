//! Starting the service, the one way `learner train`, `learner serve`, the benches and the tests do
//! it: bind the gRPC port, serve the handlers on the shared state, relay a stop request to the
//! state and, if asked, serve the metrics endpoint. The [`Handle`] it returns stops it.

use std::net::SocketAddr;
use std::sync::Arc;

use anyhow::Context;
use common::auth::RequireToken;
use common::shutdown::Shutdown;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;
use tonic::transport::ServerTlsConfig;

use crate::service::metrics_server::{self, MetricsServer};
use crate::service::server;
use crate::service::state::{relay_shutdown, SharedState};
use crate::service::LearnerService;

/// Where and how the service listens.
#[derive(Debug, Clone)]
pub struct ServiceOptions {
    /// The gRPC address; port 0 picks a free one.
    pub listen: SocketAddr,
    /// The bearer token callers must present (none by default).
    pub auth: RequireToken,
    /// TLS for every connection, or `None` for plaintext.
    pub tls: Option<ServerTlsConfig>,
    /// The Prometheus endpoint's address, or `None` for no metrics endpoint.
    pub metrics_listen: Option<SocketAddr>,
}

impl ServiceOptions {
    /// A free loopback port, plaintext, no token, no metrics: benches and tests.
    pub fn loopback() -> Self {
        Self {
            listen: SocketAddr::from(([127, 0, 0, 1], 0)),
            auth: RequireToken::default(),
            tls: None,
            metrics_listen: None,
        }
    }
}

/// A running service. Dropping it stops the server at once; [`Handle::stop`] and
/// [`Handle::finished`] wait for it.
#[derive(Debug)]
pub struct Handle {
    /// The gRPC address actually bound.
    pub addr: SocketAddr,
    /// The metrics endpoint's address actually bound, if one was asked for.
    pub metrics_addr: Option<SocketAddr>,
    stop: oneshot::Sender<()>,
    server: JoinHandle<Result<(), tonic::transport::Error>>,
    metrics: Option<MetricsServer>,
}

/// Starts serving `state` as `options` say until [`Handle::stop`] or until `shutdown` is
/// requested (which is also relayed to the state, so that the orchestrator or the lease thread
/// ends).
pub async fn start(
    state: Arc<SharedState>,
    options: ServiceOptions,
    shutdown: &Shutdown,
) -> anyhow::Result<Handle> {
    let (listener, addr) = server::bind(options.listen)
        .await
        .with_context(|| format!("binding {}", options.listen))?;
    let metrics = match options.metrics_listen {
        Some(metrics_addr) => Some(
            metrics_server::start(metrics_addr, state.clone())
                .await
                .with_context(|| format!("--metrics-listen {metrics_addr}"))?,
        ),
        None => None,
    };
    tokio::spawn(relay_shutdown(state.clone(), shutdown.clone()));
    let (stop, stopped) = oneshot::channel::<()>();
    let requested = shutdown.clone();
    let server = tokio::spawn(server::serve(
        listener,
        LearnerService::new(state),
        options.auth,
        options.tls,
        async move {
            // On `stop` (or the handle dropped), or at once on a stop request: nothing a call
            // could still commit after the orchestrator closed the board counts.
            tokio::select! {
                _ = stopped => {}
                () = requested.requested() => {}
            }
        },
    ));
    Ok(Handle {
        addr,
        metrics_addr: metrics.as_ref().map(|m| m.addr),
        stop,
        server,
        metrics,
    })
}

impl Handle {
    /// Stops serving (in-flight calls get the server's grace) and waits until it has; the
    /// metrics endpoint stops last, so the final counters stay readable until then.
    pub async fn stop(self) -> anyhow::Result<()> {
        let _ = self.stop.send(());
        self.server.await.context("server task")??;
        drop(self.metrics);
        Ok(())
    }

    /// Waits until the server ends by itself (a stop request, or a failure), then stops.
    pub async fn finished(self) -> anyhow::Result<()> {
        let Handle {
            stop,
            server,
            metrics,
            ..
        } = self;
        let served = server.await.context("server task")?;
        drop((stop, metrics));
        Ok(served?)
    }
}
