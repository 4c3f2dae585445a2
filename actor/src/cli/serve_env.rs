//! `actor serve-env`: serves the environment over gRPC (`proto/windfarm/v1/env.proto`) until
//! SIGTERM or Ctrl-C, for clients such as the `windfarm_gym` Python package.
//!
//! ```text
//! actor serve-env --listen 127.0.0.1:50052 --envs 64
//! ```
//!
//! Prints `listening on ADDR` on stdout once bound (port 0 picks a free port). With
//! `WINDFARM_TOKEN` set, every call must carry `authorization: Bearer <token>`.

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use common::auth::RequireToken;

use crate::env_service::registry::{BoxLibraries, Limits, Registry};
use crate::env_service::{server, EnvService};

/// Arguments of `actor serve-env`.
#[derive(Debug, clap::Args)]
pub struct ServeEnvArgs {
    /// Address to listen on; port 0 picks a free port (the bound address is printed).
    #[arg(long, default_value = "127.0.0.1:50052")]
    pub listen: SocketAddr,
    /// Most environments open at once, all clients together.
    #[arg(long, default_value_t = 64)]
    pub envs: usize,
    /// Seed of the turbulence box libraries (as `actor episode --seed`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Close an environment that no call used for this long, when room is needed, s.
    #[arg(long, default_value_t = 600.0)]
    pub idle_close_s: f64,
    /// Folder where turbulence boxes are generated once and memory-mapped afterwards. Default:
    /// `$WINDFARM_BOX_CACHE`, else `$HOME/.cache/windfarm-rl/boxes`.
    #[arg(long)]
    pub box_cache: Option<PathBuf>,
}

/// Runs `actor serve-env`.
pub fn run(args: ServeEnvArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.envs >= 1, "--envs must be at least 1");
    anyhow::ensure!(
        args.idle_close_s.is_finite() && args.idle_close_s > 0.0,
        "--idle-close-s must be positive, got {}",
        args.idle_close_s
    );
    let auth = RequireToken::from_env().map_err(anyhow::Error::msg)?;
    let registry = Arc::new(Registry::new(
        Limits {
            max_envs: args.envs,
            idle_close: Duration::from_secs_f64(args.idle_close_s),
        },
        BoxLibraries {
            seed: args.seed,
            cache_dir: crate::worker::box_cache_dir(args.box_cache.clone()),
        },
    ));
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    runtime.block_on(async {
        let (listener, bound) = server::bind(args.listen)
            .await
            .with_context(|| format!("cannot listen on {}", args.listen))?;
        // The exact line tests and scripts parse to find the port.
        println!("listening on {bound}");
        std::io::stdout().flush()?;
        tracing::info!(%bound, max_envs = args.envs, token = auth.is_enabled(), "environment service up");
        server::serve(listener, EnvService::new(registry), auth, shutdown_signal()).await?;
        tracing::info!("environment service stopped");
        anyhow::Ok(())
    })
}

/// Resolves on SIGTERM or Ctrl-C.
async fn shutdown_signal() {
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .expect("install SIGTERM handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {},
        _ = term.recv() => {},
    }
}
