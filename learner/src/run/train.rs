//! `learner train`: sets up a run (new or resumed), serves the gRPC API, starts local actors if
//! asked, and drives the orchestrator to the end of the run.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use common::auth::RequireToken;

use crate::run::config::RunConfig;
use crate::run::dir::RunDir;
use crate::run::local_actors::LocalActors;
use crate::service::counters::RunCounters;
use crate::service::rate_limiter::RateLimiter;
use crate::service::state::{RunDescription, SharedState};
use crate::service::LearnerService;
use crate::trainer::orchestrator::progress::RunProgress;
use crate::trainer::orchestrator::Orchestrator;

/// Arguments of `learner train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Run config (TOML). Without it (and without --resume) the embedded quick config runs.
    #[arg(long, conflicts_with = "resume")]
    pub config: Option<PathBuf>,
    /// Continue the run in this folder from its newest checkpoint.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Folder that holds run folders.
    #[arg(long, default_value = "runs")]
    pub runs_dir: PathBuf,
    /// Start this many actor processes on loopback.
    #[arg(long, default_value_t = 0)]
    pub local_actors: usize,
    /// Environments per local actor.
    #[arg(long, default_value_t = 1)]
    pub envs: usize,
    /// Listen address; overrides `[service] listen` (port 0 picks a free port).
    #[arg(long)]
    pub listen: Option<SocketAddr>,
    /// libtorch intra-op threads (default: 1 when local actors share the cores, else all).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// A run ready to start: config, folder and, when resumed, the restored learner.
struct Prepared {
    config: RunConfig,
    run: RunDir,
    resumed: Option<(
        crate::trainer::sac::Sac,
        crate::trainer::replay::ReplayBuffer,
        RunProgress,
    )>,
}

fn prepare(args: &TrainArgs) -> anyhow::Result<Prepared> {
    if let Some(folder) = &args.resume {
        let run = RunDir::open(folder)?;
        let config = RunConfig::from_file(&run.config())?;
        let latest = run.latest_checkpoint()?.with_context(|| {
            format!(
                "{} has no checkpoint yet; start it again without --resume",
                folder.display()
            )
        })?;
        let (sac, replay) = crate::trainer::checkpoint::load(&latest, tch::Device::Cpu)?;
        let replay =
            replay.with_context(|| format!("{}: no replay buffer saved", latest.display()))?;
        let progress = RunProgress::load(&latest)?;
        tracing::info!(checkpoint = %latest.display(), env_steps = progress.env_steps, updates = sac.updates_done, "resuming");
        return Ok(Prepared {
            config,
            run,
            resumed: Some((sac, replay, progress)),
        });
    }
    let config = match &args.config {
        Some(path) => RunConfig::from_file(path)?,
        None => RunConfig::quick(),
    };
    let root = args.runs_dir.join(&config.name);
    if root.join("checkpoints").join("latest").exists() {
        anyhow::bail!(
            "{} already holds a run with checkpoints; continue it with --resume {0} or pick another name",
            root.display()
        );
    }
    let run = RunDir::create(&root)?;
    std::fs::write(run.config(), config.to_toml_string())?;
    Ok(Prepared {
        config,
        run,
        resumed: None,
    })
}

/// Runs `learner train` to the end of the run (or until SIGTERM / Ctrl-C).
pub async fn train(
    args: TrainArgs,
    shutdown: impl std::future::Future<Output = ()>,
) -> anyhow::Result<()> {
    let prepared = prepare(&args)?;
    let threads = args.threads.unwrap_or(if args.local_actors > 0 {
        1
    } else {
        num_threads()
    });
    crate::trainer::torch_setup::set_threads(threads);
    let Prepared {
        config,
        run,
        resumed,
    } = prepared;
    let (env_steps, updates) = resumed
        .as_ref()
        .map_or((0, 0), |(sac, _, p)| (p.env_steps, sac.updates_done));
    let limiter = Arc::new(RateLimiter::resumed(
        &config.sac,
        &config.rate_limiter,
        env_steps,
        updates,
    ));
    let counters = RunCounters::new();
    counters
        .updates_done
        .store(updates, std::sync::atomic::Ordering::Relaxed);
    let mut description = RunDescription::new(
        &config.env,
        config.name.clone(),
        config.seed,
        Duration::from_secs_f64(config.service.lease_s),
    );
    description.stochastic_evaluation = config.schedule.stochastic_evaluation;
    let (state, inbox) = SharedState::new(description, counters, limiter);

    let listen = match args.listen {
        Some(addr) => addr,
        None => config.service.listen.parse().with_context(|| {
            format!(
                "config field `service.listen`: `{}` is not an address",
                config.service.listen
            )
        })?,
    };
    let auth = RequireToken::from_env()?;
    let (listener, bound) = crate::service::server::bind(listen).await?;
    println!("listening on {bound}");
    tracing::info!(%bound, run = %run.root().display(), token = auth.is_enabled(), "learner serving");
    let (stop_server, server_stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(crate::service::server::serve(
        listener,
        LearnerService::new(state.clone()),
        auth,
        async {
            let _ = server_stopped.await;
        },
    ));
    let mut actors = if args.local_actors > 0 {
        // Boxes depend on `env.boxes` only, so the runs in one folder (a study) share them.
        let box_cache = run.root().parent().unwrap_or(run.root()).join("box-cache");
        Some(LocalActors::spawn(
            args.local_actors,
            args.envs,
            bound,
            &box_cache,
        )?)
    } else {
        None
    };
    let orchestrator = Orchestrator::new(config, run, state.clone(), inbox, resumed)?;
    let mut work = tokio::task::spawn_blocking(move || orchestrator.run());
    let outcome = tokio::select! {
        finished = &mut work => Some(finished.context("orchestrator thread panicked")?),
        () = shutdown => None,
    };
    match outcome {
        Some(result) => {
            result?;
            drain_actors(&state).await;
            if let Some(actors) = actors.as_mut() {
                actors.wait(Duration::from_secs(10));
            }
        }
        None => {
            tracing::info!("stopping on signal; resume from the newest checkpoint with --resume")
        }
    }
    drop(actors);
    let _ = stop_server.send(());
    server.await.context("server task")??;
    Ok(())
}

/// After the run, keeps serving until every actor has been told to shut down (they learn it at
/// their next `NextTask`) or has gone silent, for at most two lease lengths.
async fn drain_actors(state: &SharedState) {
    let deadline = tokio::time::Instant::now() + 2 * state.run.lease;
    while tokio::time::Instant::now() < deadline {
        state.expire(std::time::Instant::now());
        if state.registry().is_empty() {
            return;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    tracing::warn!(
        actors = state.registry().len(),
        "actors still registered after the run; stopping anyway"
    );
}

fn num_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
