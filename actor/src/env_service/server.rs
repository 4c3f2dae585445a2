//! Serving the environment service: bind, serve with the bearer-token check of `common::auth`, stop
//! on a signal. Accepted connections get `TCP_NODELAY`: a step is one small request and one small
//! reply, and Nagle's algorithm with delayed acknowledgements would add ≈ 40 ms to each. After the signal, in-flight calls may finish for at most [`SHUTDOWN_GRACE`], so a
//! client that keeps its connection open cannot hold the process.

use std::future::Future;
use std::net::SocketAddr;
use std::time::Duration;

use common::auth::RequireToken;
use common::proto::environment_server::EnvironmentServer;
use tokio::net::TcpListener;
use tokio_stream::wrappers::TcpListenerStream;
use tokio_stream::StreamExt;

use super::EnvService;

/// How long in-flight calls may run on after the shutdown signal.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

/// Binds `addr`; port 0 picks a free port. Returns the listener and the address actually bound.
pub async fn bind(addr: SocketAddr) -> std::io::Result<(TcpListener, SocketAddr)> {
    let listener = TcpListener::bind(addr).await?;
    let local = listener.local_addr()?;
    Ok((listener, local))
}

/// Serves `service` on `listener` until `shutdown` completes (plus at most [`SHUTDOWN_GRACE`]).
pub async fn serve(
    listener: TcpListener,
    service: EnvService,
    auth: RequireToken,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), tonic::transport::Error> {
    let (signalled_tx, signalled_rx) = tokio::sync::oneshot::channel::<()>();
    let incoming = TcpListenerStream::new(listener).map(|accepted| {
        let stream = accepted?;
        stream.set_nodelay(true)?;
        Ok::<_, std::io::Error>(stream)
    });
    let server = tonic::transport::Server::builder()
        .add_service(EnvironmentServer::with_interceptor(service, auth))
        .serve_with_incoming_shutdown(incoming, async move {
            shutdown.await;
            let _ = signalled_tx.send(());
        });
    tokio::select! {
        result = server => result,
        () = async move {
            match signalled_rx.await {
                Ok(()) => tokio::time::sleep(SHUTDOWN_GRACE).await,
                Err(_) => std::future::pending().await,
            }
        } => {
            tracing::warn!("connections still open after the shutdown grace; stopping anyway");
            Ok(())
        }
    }
}
