//! The actor worker (`actor work`): registers with the learner, follows its weight broadcast, and
//! runs `--envs K` environments, each in its own thread, pulling leased tasks until the learner says
//! the run is over.
//!
//! * Unreachable learner: reconnect with exponential backoff (0.1 s doubling to 5 s), then register
//!   again under a new id; the tasks of the old id are re-issued by the learner when their leases
//!   expire.
//! * SIGTERM / Ctrl-C raise the process's [`Shutdown`]: every environment abandons its episode
//!   before its next step (an unfinished task is simply not reported; the learner re-issues it
//!   when its lease runs out), registration stops retrying, and the process exits 0, usually
//!   within a step. Work that cannot be cut short (generating a turbulence box, building the LUT
//!   for an evaluation) is abandoned by exiting 0 anyway [`EXIT_DEADLINE`] after the signal; the
//!   box cache is written to a temporary folder and renamed, so nothing half-written remains.
//! * Every environment of one actor shares the process's Mann boxes and LUT.

pub mod connection;
pub mod policy_set;
pub mod task_runner;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock, RwLock};
use std::time::Duration;

use common::controller::{set_capable_controllers, ControllerKind};
use common::proto::{next_task_reply, Capabilities, NextTaskRequest};
use common::shutdown::{Shutdown, StopSignals};

use crate::env::{MannSource, WindFarmEnv};
use crate::physics::dwm::DwmConfig;
use connection::Backoff;
use policy_set::SharedPolicy;
use task_runner::{TaskContext, TaskOutcome};

/// Arguments of `actor work`.
#[derive(Debug, clap::Args)]
pub struct WorkerArgs {
    /// The learner's address, and its CA for TLS.
    #[command(flatten)]
    pub address: connection::LearnerAddress,
    /// Environments stepped in parallel by this process (one thread each).
    #[arg(long, default_value_t = 1)]
    pub envs: usize,
    /// Name in the learner's logs (default: host name and process id).
    #[arg(long)]
    pub name: Option<String>,
    /// Folder where turbulence boxes are generated once and memory-mapped afterwards (shared by
    /// every actor on the machine). Default: `$WINDFARM_BOX_CACHE`, else
    /// `$HOME/.cache/windfarm-rl/boxes`.
    #[arg(long)]
    pub box_cache: Option<PathBuf>,
}

/// The box cache folder: the flag, `$WINDFARM_BOX_CACHE`, or `$HOME/.cache/windfarm-rl/boxes`.
pub fn box_cache_dir(flag: Option<PathBuf>) -> Option<PathBuf> {
    flag.or_else(|| std::env::var_os("WINDFARM_BOX_CACHE").map(PathBuf::from))
        .or_else(|| {
            std::env::var_os("HOME")
                .map(|home| PathBuf::from(home).join(".cache/windfarm-rl/boxes"))
        })
}

/// How long after a stop request the process exits even if an environment is still busy.
pub const EXIT_DEADLINE: Duration = Duration::from_secs(4);

/// How one environment loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LoopEnd {
    /// The learner said the run is over.
    Finished,
    /// A stop was requested (signal).
    Stopped,
    /// The learner became unreachable or forgot this actor: register again.
    Reconnect,
}

/// Runs the worker until the run finishes or a signal arrives.
pub fn run(args: WorkerArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.envs >= 1, "--envs must be at least 1");
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    let stop = Shutdown::new();
    let signals = runtime.block_on(async { StopSignals::install() })?;
    runtime.spawn(signals.forward_to(stop.clone()));
    runtime.spawn(exit_after_deadline(stop.clone()));
    let name = args
        .name
        .clone()
        .unwrap_or_else(|| format!("{}/pid-{}", hostname(), std::process::id()));
    let mut capabilities = Capabilities {
        environments: args.envs as u32,
        runs_policy: true,
        external_simulator: false,
        can_collect_expert: true,
        ..Default::default()
    };
    set_capable_controllers(
        &mut capabilities,
        &[
            ControllerKind::Greedy,
            ControllerKind::Lut,
            ControllerKind::Expert,
            ControllerKind::Policy,
        ],
    );
    let lut = OnceLock::new();
    let box_cache = box_cache_dir(args.box_cache.clone());
    let mut backoff = Backoff::default();
    loop {
        let Some(session) = runtime.block_on(connection::register(
            &args.address,
            &name,
            &capabilities,
            &stop,
        ))?
        else {
            return Ok(());
        };
        let policy: SharedPolicy = Arc::new(RwLock::new(Default::default()));
        let session_stop = Arc::new(AtomicBool::new(false));
        let follower = runtime.spawn(connection::follow_weights(
            session.clone(),
            policy.clone(),
            session_stop.clone(),
        ));
        let beat = runtime.spawn(connection::heartbeat(
            session.clone(),
            session.lease / 3,
            session_stop.clone(),
        ));
        let source = Arc::new(MannSource::new(
            session.env_config.boxes.seed,
            session.env_config.boxes.grid_points,
            box_cache.clone(),
        ));
        let ends: Vec<anyhow::Result<LoopEnd>> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..args.envs)
                .map(|_| {
                    let ctx = TaskContext {
                        session: &session,
                        policy: &policy,
                        lut: &lut,
                        stop: &stop,
                        runtime: runtime.handle(),
                    };
                    let source = source.clone();
                    scope.spawn(move || {
                        let env = WindFarmEnv::new(
                            ctx.session.env_config.clone(),
                            DwmConfig::default(),
                            source,
                        )?;
                        environment_loop(&ctx, env)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|_| Err(anyhow::anyhow!("environment thread panicked")))
                })
                .collect()
        });
        session_stop.store(true, Ordering::Relaxed);
        follower.abort();
        beat.abort();
        let mut reconnect = false;
        for end in ends {
            match end? {
                LoopEnd::Finished | LoopEnd::Stopped => {}
                LoopEnd::Reconnect => reconnect = true,
            }
        }
        if !reconnect || stop.is_requested() {
            tracing::info!("worker stopped");
            return Ok(());
        }
        runtime.block_on(connection::pause(backoff.next_delay(), &stop));
    }
}

/// Pulls and runs tasks in one environment until the run ends, a stop, or a lost connection.
fn environment_loop(ctx: &TaskContext<'_>, mut env: WindFarmEnv) -> anyhow::Result<LoopEnd> {
    loop {
        if ctx.stop.is_requested() {
            return Ok(LoopEnd::Stopped);
        }
        let held = ctx
            .policy
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .held_version();
        let mut client = ctx.session.client.clone();
        let request = NextTaskRequest {
            actor_id: ctx.session.actor_id,
            policy_version: held,
        };
        let reply = match ctx.runtime.block_on(client.next_task(request)) {
            Ok(reply) => reply.into_inner(),
            Err(status) => {
                tracing::warn!(code = ?status.code(), message = status.message(), "NextTask failed; reconnecting");
                return Ok(LoopEnd::Reconnect);
            }
        };
        match reply.reply {
            Some(next_task_reply::Reply::Task(task)) => {
                if task_runner::run_task(ctx, &mut env, &task)? == TaskOutcome::Abandoned
                    && ctx.stop.is_requested()
                {
                    return Ok(LoopEnd::Stopped);
                }
            }
            Some(next_task_reply::Reply::Wait(wait)) => {
                let pause = Duration::from_secs_f64(wait.retry_after_s.clamp(0.01, 5.0));
                ctx.runtime.block_on(connection::pause(pause, ctx.stop));
            }
            Some(next_task_reply::Reply::Shutdown(shutdown)) => {
                tracing::info!(reason = %shutdown.reason, "learner says shut down");
                return Ok(LoopEnd::Finished);
            }
            None => anyhow::bail!("NextTask reply without content"),
        }
    }
}

/// Ends the process with status 0 [`EXIT_DEADLINE`] after a stop request, in case an environment
/// is inside work that does not look at the request (it returns normally long before, as a rule).
async fn exit_after_deadline(stop: Shutdown) {
    stop.requested().await;
    tokio::time::sleep(EXIT_DEADLINE).await;
    tracing::warn!(
        deadline_s = EXIT_DEADLINE.as_secs_f64(),
        "an environment is still busy after the stop request; exiting without it"
    );
    std::process::exit(0);
}

fn hostname() -> String {
    std::fs::read_to_string("/etc/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "host".into())
}
