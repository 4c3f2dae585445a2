//! `learner train`: sets up a run (new or resumed), serves the gRPC API, starts local actors if
//! asked, and drives the orchestrator to the end of the run or to a requested stop.
//!
//! One [`Shutdown`] reaches every part: the orchestrator (as an event, and checked between
//! updates), the server (graceful stop), the local actors (SIGTERM, then SIGKILL after
//! [`ACTOR_GRACE`]). This function returns only when all of them are done.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use common::auth::RequireToken;
use common::shutdown::Shutdown;

use crate::orchestrator::progress::RunProgress;
use crate::orchestrator::{AgentSetup, Orchestrator, RunOutcome, Start};
use crate::records::config::RunConfig;
use crate::records::dir::RunDir;
use crate::run::existing::{existing_run, Existing};
use crate::run::local_actors::LocalActors;
use crate::service::counters::RunCounters;
use crate::service::rate_limiter::RateLimiter;
use crate::service::state::{RunDescription, SharedState};
use crate::service::ServiceOptions;

/// Arguments of `learner train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Run config (TOML). Without it (and without --resume) the embedded quick config runs.
    #[arg(long, conflicts_with = "resume")]
    pub config: Option<PathBuf>,
    /// Continue the run in this folder from its newest checkpoint (or, when it was stopped before
    /// pretraining finished, from its demonstrations).
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Start the run, or continue it from its newest checkpoint if its folder already holds one
    /// (a finished run is left as it is): the command line for containers that get restarted.
    #[arg(long, conflicts_with = "resume")]
    pub resume_existing: bool,
    /// Train the runs in these folders (each holding its `config.toml`, as `learner study`
    /// writes them) as one population: one learner, one actor pool, the agents' networks
    /// stacked (docs/training.md, "Populations"). Each run continues from its newest checkpoint
    /// if it has one; the runs may differ only in name, seed, arm and demonstration episodes.
    #[arg(long, num_args = 1.., value_name = "RUN_DIR", conflicts_with_all = ["config", "resume", "resume_existing"])]
    pub population: Vec<PathBuf>,
    /// Start a new run from another run's checkpoint: `RUN` (its newest checkpoint) or
    /// `RUN/checkpoints/step_N`, with the parent's config, replay buffer, optimiser state and
    /// rows up to there (docs/training.md, "Reproducible probes and branching"). Needs --name.
    #[arg(long, value_name = "CHECKPOINT", requires = "name", conflicts_with_all = ["config", "resume", "resume_existing", "population"])]
    pub branch_from: Option<PathBuf>,
    /// The branched run's name (its folder under --runs-dir).
    #[arg(long, requires = "branch_from")]
    pub name: Option<String>,
    /// A config key the branch changes, `key=value` with a dotted key and a TOML value, e.g.
    /// `--set finetune.bc_weight=0.5`; repeatable. Keys that cannot change mid-run are refused.
    #[arg(long = "set", value_name = "KEY=VALUE", requires = "branch_from")]
    pub sets: Vec<String>,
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
    /// TLS certificate and key for the gRPC API (plaintext without).
    #[command(flatten)]
    pub tls: crate::service::server::ServerTlsArgs,
    /// Serve Prometheus text metrics at http://ADDR/metrics (port 0 picks a free port).
    #[arg(long)]
    pub metrics_listen: Option<SocketAddr>,
}

/// The run in `folder` as it stands: from its newest checkpoint, from its stored demonstrations
/// (stopped before pretraining finished) or, with `fresh_ok`, from the start.
fn existing_agent(folder: &Path, fresh_ok: bool) -> anyhow::Result<AgentSetup> {
    let run = RunDir::open(folder)?;
    let config = RunConfig::from_file(&run.config())?;
    let Some(latest) = run.latest_checkpoint()? else {
        // Stopped before pretraining finished: the demonstrations are all there is to keep,
        // and phase 1 uses them again.
        anyhow::ensure!(
            fresh_ok || run.demos().is_file(),
            "{} has no checkpoint and no demonstrations yet; start it again without --resume",
            folder.display()
        );
        tracing::info!(run = %folder.display(), "no checkpoint yet: starting from the beginning (stored demonstrations are used)");
        return Ok(AgentSetup {
            config,
            run,
            start: Start::Fresh,
        });
    };
    let (sac, replay) = crate::trainer::checkpoint::load(&latest, tch::Device::Cpu)?;
    let replay = replay.with_context(|| format!("{}: no replay buffer saved", latest.display()))?;
    let progress = RunProgress::load(&latest)?;
    tracing::info!(checkpoint = %latest.display(), env_steps = progress.env_steps, updates = sac.updates_done, interrupted = progress.interrupted, "resuming");
    Ok(AgentSetup {
        config,
        run,
        start: Start::Checkpoint(Box::new((sac, replay, progress))),
    })
}

/// The agents `args` asks for: one run (new or resumed) or the population of `--population`.
fn prepare(args: &TrainArgs) -> anyhow::Result<Vec<AgentSetup>> {
    if !args.population.is_empty() {
        let agents = args
            .population
            .iter()
            .map(|folder| existing_agent(folder, true))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let configs: Vec<RunConfig> = agents.iter().map(|a| a.config.clone()).collect();
        crate::records::population::check(&configs)?;
        return Ok(agents);
    }
    if let Some(folder) = &args.resume {
        return Ok(vec![existing_agent(folder, false)?]);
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
    Ok(vec![AgentSetup {
        config,
        run,
        start: Start::Fresh,
    }])
}

/// Where agent `setup` starts: `(env_steps, updates)`.
fn start_counts(setup: &AgentSetup) -> (u64, u64) {
    match &setup.start {
        Start::Checkpoint(parts) => (parts.2.env_steps, parts.0.updates_done),
        Start::Fresh => (0, 0),
    }
}

/// How long local actors get to exit after SIGTERM before they are killed.
const ACTOR_GRACE: Duration = Duration::from_secs(5);

/// Runs `learner train` to the end of the run, or until `shutdown` is raised (SIGTERM, Ctrl-C):
/// then the orchestrator writes a stop checkpoint, local actors are stopped, the server closes and
/// this returns `Ok`.
pub async fn train(mut args: TrainArgs, shutdown: Shutdown) -> anyhow::Result<()> {
    if args.resume_existing {
        match existing_run(args.config.as_deref(), &args.runs_dir)? {
            Existing::Start => {}
            Existing::Resume(folder) => {
                tracing::info!(run = %folder.display(), "the run exists: resuming it");
                args.config = None;
                args.resume = Some(folder);
            }
            Existing::Finished(folder) => {
                println!("run already finished: {}", folder.display());
                return Ok(());
            }
        }
    }
    if let (Some(from), Some(name)) = (&args.branch_from, &args.name) {
        let folder = crate::run::branch::create(from, name, &args.sets, &args.runs_dir)?;
        println!("branched into {}", folder.display());
        args.resume = Some(folder);
    }
    let agents = prepare(&args)?;
    let deterministic = agents[0].config.schedule.deterministic;
    let threads = if deterministic {
        // One intra-op thread: the same reductions in the same order on every run.
        if args.threads.is_some_and(|t| t != 1) {
            tracing::warn!("deterministic mode trains on one libtorch thread; --threads ignored");
        }
        1
    } else {
        args.threads.unwrap_or(if args.local_actors > 0 {
            1
        } else {
            num_threads()
        })
    };
    crate::trainer::torch_setup::set_threads(threads);
    let limiters = agents
        .iter()
        .map(|agent| {
            let (env_steps, updates) = start_counts(agent);
            Arc::new(RateLimiter::resumed(
                agent.config.sac.update_schedule(),
                &agent.config.rate_limiter,
                env_steps,
                updates,
            ))
        })
        .collect();
    let counters = RunCounters::new();
    counters.updates_done.store(
        start_counts(&agents[0]).1,
        std::sync::atomic::Ordering::Relaxed,
    );
    let config = agents[0].config.clone();
    let run_name = match agents.len() {
        1 => config.name.clone(),
        n => format!("{} and {} more (population)", config.name, n - 1),
    };
    let description = RunDescription::new(
        &config.env,
        run_name,
        config.seed,
        Duration::from_secs_f64(config.service.lease_s),
    );
    let (state, inbox) = SharedState::new(description, counters, limiters);

    let listen = match args.listen {
        Some(addr) => addr,
        None => config.service.listen.parse().with_context(|| {
            format!(
                "config field `service.listen`: `{}` is not an address",
                config.service.listen
            )
        })?,
    };
    let options = ServiceOptions {
        listen,
        auth: RequireToken::from_env()?,
        tls: args.tls.config()?,
        metrics_listen: args.metrics_listen,
    };
    let (token, tls) = (options.auth.is_enabled(), options.tls.is_some());
    let service = crate::service::start(state.clone(), options, &shutdown).await?;
    let bound = service.addr;
    println!("listening on {bound}");
    if let Some(metrics) = service.metrics_addr {
        println!("metrics on {metrics}");
    }
    let run_root = agents[0].run.root().to_path_buf();
    tracing::info!(%bound, run = %run_root.display(), agents = agents.len(), token, tls, "learner serving");
    let actors = if args.local_actors > 0 {
        // Boxes depend on `env.boxes` only, so the runs in one folder (a study) share them.
        let box_cache = run_root.parent().unwrap_or(&run_root).join("box-cache");
        Some(LocalActors::spawn(
            args.local_actors,
            args.envs,
            bound,
            &box_cache,
        )?)
    } else {
        None
    };
    let resume_line = if agents.len() == 1 {
        format!("--resume {}", run_root.display())
    } else {
        let folders: Vec<String> = agents
            .iter()
            .map(|a| a.run.root().display().to_string())
            .collect();
        format!("--population {}", folders.join(" "))
    };
    let orchestrator = Orchestrator::new(agents, state, inbox, shutdown.clone())?;
    let mut work = tokio::task::spawn_blocking(move || orchestrator.run());
    let outcome = tokio::select! {
        outcome = &mut work => outcome,
        () = shutdown.requested() => {
            // The actors stop while the orchestrator writes its checkpoint.
            if let Some(actors) = &actors {
                actors.terminate();
            }
            work.await
        }
    }
    .context("orchestrator thread panicked")?;
    if let Some(mut actors) = actors {
        if matches!(outcome, Ok(RunOutcome::Finished)) {
            // They leave by themselves once told the run is over.
            actors.wait(Duration::from_secs(10)).await;
        }
        actors.stop(ACTOR_GRACE).await;
    }
    service.stop().await?;
    if outcome? == RunOutcome::Stopped {
        tracing::info!("stopped; continue with: learner train {resume_line}");
    }
    Ok(())
}

fn num_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
