//! The `learner` binary: parses the command line and hands off to the library.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use clap::{Parser, Subcommand};
use common::env_config::EnvConfig;
use learner::service::counters::RunCounters;
use learner::service::rate_limiter::RateLimiter;
use learner::service::server;
use learner::service::state::{RunDescription, SharedState};
use learner::service::LearnerService;

/// Command line of the `learner` binary.
#[derive(Debug, Parser)]
#[command(
    name = "learner",
    version,
    about = "RL learner for wind-farm yaw control"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Serve the gRPC API with no training run (phase idle) until SIGTERM or Ctrl-C: actors can
    /// register and query status; there is no work to hand out.
    Serve {
        /// Address to listen on; port 0 picks a free port (the bound address is printed).
        #[arg(long, default_value = "127.0.0.1:50051")]
        listen: SocketAddr,
    },
    /// Run a training run: demonstrations, pretraining, online SAC, snapshots and evaluation.
    Train(learner::run::train::TrainArgs),
    /// Run a study (every pretraining level × seed of the config's `[study]`), then its report.
    Study(learner::study::StudyArgs),
    /// Write the summary, report and figures of a study folder or a run folder.
    Report(learner::report::ReportArgs),
    /// Write a checkpoint's actor as a policy file for `actor episode --controller policy`.
    ExportPolicy(learner::run::export::ExportArgs),
    /// Measure throughput (e.g. `learner bench sac --batch 256 --threads 1 --json`).
    Bench {
        #[command(subcommand)]
        target: learner::bench::BenchTarget,
    },
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .init();
    match Cli::parse().command {
        Command::Train(args) => learner::run::train::train(args, shutdown_signal()).await?,
        Command::Study(args) => learner::study::study(args, shutdown_signal()).await?,
        Command::Report(args) => learner::report::run(&args)?,
        Command::ExportPolicy(args) => learner::run::export::run(&args)?,
        Command::Serve { listen } => {
            let (listener, bound) = server::bind(listen).await?;
            // The exact line tests and scripts parse to find the port.
            println!("listening on {bound}");
            tracing::info!(%bound, "learner serving");
            let run = RunDescription::new(
                &EnvConfig::default(),
                "idle".into(),
                0,
                Duration::from_secs(30),
            );
            let limiter = Arc::new(RateLimiter::new(&Default::default(), &Default::default()));
            let (state, _inbox) = SharedState::new(run, RunCounters::new(), limiter);
            let auth = common::auth::RequireToken::from_env()?;
            server::serve(
                listener,
                LearnerService::new(state),
                auth,
                shutdown_signal(),
            )
            .await?;
            tracing::info!("learner stopped cleanly");
        }
        Command::Bench { target } => learner::bench::run(&target).await?,
    }
    Ok(())
}

/// Resolves on SIGTERM or Ctrl-C.
async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
            .expect("install SIGTERM handler");
        tokio::select! {
            _ = ctrl_c => {},
            _ = term.recv() => {},
        }
    }
    #[cfg(not(unix))]
    let _ = ctrl_c.await;
}
