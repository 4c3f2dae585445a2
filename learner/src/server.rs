//! The `windfarm.v1.Learner` gRPC service and how it is served.
//!
//! [`serve`] serves on a bound TCP listener until `shutdown` resolves, then lets in-flight calls
//! finish (tonic's graceful shutdown) for at most [`SHUTDOWN_GRACE`]: a client that never closes its
//! connection cannot keep the learner from stopping.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use common::proto::learner_server::{Learner, LearnerServer};
use common::proto::{StatusReply, StatusRequest};
use tokio::net::TcpListener;
use tokio_stream::wrappers::TcpListenerStream;
use tonic::{Request, Response};

use crate::counters::RunCounters;

/// The service implementation: answers RPCs from the shared run state.
#[derive(Debug, Clone)]
pub struct LearnerService {
    counters: Arc<RunCounters>,
}

impl LearnerService {
    /// A service reporting the given counters.
    pub fn new(counters: Arc<RunCounters>) -> Self {
        Self { counters }
    }
}

#[tonic::async_trait]
impl Learner for LearnerService {
    async fn status(
        &self,
        _request: Request<StatusRequest>,
    ) -> Result<Response<StatusReply>, tonic::Status> {
        Ok(Response::new(self.counters.status()))
    }
}

/// How long in-flight calls may run on after the shutdown signal.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

/// Serves `service` on `listener` until `shutdown` completes, plus at most [`SHUTDOWN_GRACE`].
pub async fn serve(
    listener: TcpListener,
    service: LearnerService,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), tonic::transport::Error> {
    let (signalled_tx, signalled_rx) = tokio::sync::oneshot::channel::<()>();
    let server = tonic::transport::Server::builder()
        .add_service(LearnerServer::new(service))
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
