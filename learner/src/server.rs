//! The `windfarm.v1.Learner` gRPC service and how it is served.
//!
//! [`serve`] binds a TCP listener, serves until `shutdown` resolves, then lets in-flight calls finish
//! (tonic's graceful shutdown) before returning.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;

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

/// Serves `service` on `listener` until `shutdown` completes.
pub async fn serve(
    listener: TcpListener,
    service: LearnerService,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), tonic::transport::Error> {
    tonic::transport::Server::builder()
        .add_service(LearnerServer::new(service))
        .serve_with_incoming_shutdown(TcpListenerStream::new(listener), shutdown)
        .await
}

/// Binds `addr`; port 0 picks a free port. Returns the listener and the address actually bound.
pub async fn bind(addr: SocketAddr) -> std::io::Result<(TcpListener, SocketAddr)> {
    let listener = TcpListener::bind(addr).await?;
    let local = listener.local_addr()?;
    Ok((listener, local))
}
