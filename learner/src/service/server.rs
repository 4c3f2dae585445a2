//! How the `windfarm.v1.Learner` service is served: binding, serving, graceful shutdown.
//!
//! [`serve`] serves on a bound TCP listener until `shutdown` resolves, then lets in-flight calls
//! finish (tonic's graceful shutdown) for at most [`SHUTDOWN_GRACE`]: a client that never closes its
//! connection cannot keep the learner from stopping.

use std::future::Future;
use std::net::SocketAddr;
use std::time::Duration;

use common::auth::RequireToken;
use common::proto::learner_server::LearnerServer;
use tokio::net::TcpListener;
use tokio_stream::wrappers::TcpListenerStream;

use crate::service::LearnerService;

/// How long in-flight calls may run on after the shutdown signal.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

/// Serves `service` on `listener` until `shutdown` completes, plus at most [`SHUTDOWN_GRACE`].
pub async fn serve(
    listener: TcpListener,
    service: LearnerService,
    auth: RequireToken,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), tonic::transport::Error> {
    let (signalled_tx, signalled_rx) = tokio::sync::oneshot::channel::<()>();
    let server = tonic::transport::Server::builder()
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
