//! `learner train --metrics-listen ADDR`: the run's Prometheus metrics over HTTP (axum) at
//! `GET /metrics`, plaintext (scrapers sit on the cluster network; the gRPC port is the one that
//! carries tokens and weights).
//!
//! It serves until the [`MetricsServer`] handle is dropped, so the final counters stay readable
//! while the learner drains its actors at the end of a run.

use std::net::SocketAddr;
use std::sync::Arc;

use axum::http::{header, StatusCode};
use axum::response::IntoResponse;
use axum::routing::get;
use prometheus_client::registry::Registry;

use crate::service::metrics;
use crate::service::state::SharedState;

/// The metrics endpoint of a learner; stops serving when dropped.
#[derive(Debug)]
pub struct MetricsServer {
    /// The address actually bound.
    pub addr: SocketAddr,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for MetricsServer {
    fn drop(&mut self) {
        self.task.abort();
    }
}

async fn scrape(registry: Arc<Registry>) -> impl IntoResponse {
    match metrics::render(&registry) {
        Ok(text) => (
            StatusCode::OK,
            [(header::CONTENT_TYPE, metrics::CONTENT_TYPE)],
            text,
        ),
        Err(_) => (
            StatusCode::INTERNAL_SERVER_ERROR,
            [(header::CONTENT_TYPE, "text/plain")],
            "metrics could not be encoded".to_string(),
        ),
    }
}

/// Binds `addr` (port 0 picks a free one) and serves the metrics of `state` at `/metrics`.
pub async fn start(addr: SocketAddr, state: Arc<SharedState>) -> std::io::Result<MetricsServer> {
    let listener = tokio::net::TcpListener::bind(addr).await?;
    let addr = listener.local_addr()?;
    let registry = Arc::new(metrics::registry(state));
    let app = axum::Router::new().route("/metrics", get(move || scrape(registry.clone())));
    let task = tokio::spawn(async move {
        if let Err(error) = axum::serve(listener, app).await {
            tracing::error!(%error, "metrics server stopped");
        }
    });
    Ok(MetricsServer { addr, task })
}
