//! How the `windfarm.v1.Learner` service is served: binding, TLS, serving, graceful shutdown.
//!
//! With [`ServerTlsArgs`] given (`--tls-cert FILE --tls-key FILE`) every connection must be TLS;
//! a plaintext client's connection is dropped at the handshake, and the server goes on serving the
//! others.
//!
//! [`serve`] serves on a bound TCP listener until `shutdown` resolves, then lets in-flight calls
//! finish (tonic's graceful shutdown) for at most [`SHUTDOWN_GRACE`]: a client that never closes its
//! connection cannot keep the learner from stopping.

use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use common::auth::RequireToken;
use common::proto::learner_server::LearnerServer;
use tokio::net::TcpListener;
use tokio_stream::wrappers::TcpListenerStream;
use tonic::transport::ServerTlsConfig;

use crate::service::LearnerService;

/// How long in-flight calls may run on after the shutdown signal.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

/// `--tls-cert FILE --tls-key FILE`: serve TLS with this certificate chain and key (PEM).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ServerTlsArgs {
    /// PEM certificate (chain) to serve TLS with; clients then need `--tls-ca` with its CA.
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// PEM private key of `--tls-cert`.
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
}

impl ServerTlsArgs {
    /// The TLS configuration, or `None` for plaintext.
    pub fn config(&self) -> Result<Option<ServerTlsConfig>, common::tls::TlsError> {
        match (&self.tls_cert, &self.tls_key) {
            (Some(cert), Some(key)) => common::tls::server_config(cert, key).map(Some),
            _ => Ok(None),
        }
    }
}

/// Serves `service` on `listener` (with TLS when `tls` is given) until `shutdown` completes, plus
/// at most [`SHUTDOWN_GRACE`].
pub async fn serve(
    listener: TcpListener,
    service: LearnerService,
    auth: RequireToken,
    tls: Option<ServerTlsConfig>,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), tonic::transport::Error> {
    let (signalled_tx, signalled_rx) = tokio::sync::oneshot::channel::<()>();
    let mut builder = tonic::transport::Server::builder();
    if let Some(tls) = tls {
        builder = builder.tls_config(tls)?;
    }
    let server = builder
        .add_service(LearnerServer::with_interceptor(service, auth))
        .serve_with_incoming_shutdown(TcpListenerStream::new(listener), async move {
            shutdown.await;
            let _ = signalled_tx.send(());
        });
    let grace_expired = async move {
        if signalled_rx.await.is_ok() {
            tokio::time::sleep(SHUTDOWN_GRACE).await;
        } else {
            std::future::pending::<()>().await;
        }
    };
    tokio::select! {
        result = server => result,
        () = grace_expired => {
            tracing::warn!(grace_s = SHUTDOWN_GRACE.as_secs_f64(), "connections still open after the shutdown grace; stopping anyway");
            Ok(())
        }
    }
}

/// Binds `addr`; port 0 picks a free port. Returns the listener and the address actually bound.
pub async fn bind(addr: SocketAddr) -> std::io::Result<(TcpListener, SocketAddr)> {
    let listener = TcpListener::bind(addr).await?;
    let local = listener.local_addr()?;
    Ok((listener, local))
}
