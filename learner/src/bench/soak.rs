//! `learner bench soak --actors 32 --seconds 600 --json`: a load and soak test of a real learner.
//!
//! The learner runs as a child process (`learner train`, this binary) on loopback with a run of
//! online SAC only (the paper's networks; no demonstrations, no evaluation rounds), fed by
//! `--actors` synthetic actor clients in this process. Each client registers, follows the weight
//! broadcast, asks for training work (`NextTask`), streams its episode in batches of 64
//! (`PushTransitions`, re-sending one batch per episode, which the learner must ignore) and
//! reports it. At the end the learner is stopped with SIGTERM and its `run stopped:` line is
//! compared with what the clients were told was committed: nothing may be lost or counted twice.
//!
//! Reported: ingestion and update rates over the measured span (after a warm-up of a tenth of
//! it, at most 5 s), the learner's resident memory at
//! the start and the end (and its peak), and p50/p99 latencies of `PushTransitions` (one episode's
//! stream) and `NextTask`.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Args;
use common::proto::learner_client::LearnerClient;
use common::proto::{
    next_task_reply, task, EpisodeReport, NextTaskRequest, StatusRequest, TransitionBatch,
    WatchWeightsRequest,
};
use common::shutdown::{send_signal, Signal};
use tokio::io::{BufReader, Lines};
use tokio::process::{Child, ChildStdout};
use tokio_stream::StreamExt;
use tonic::transport::Channel;

use crate::bench::runtime::{bench_batch, register};

/// Options of `learner bench soak`.
#[derive(Debug, Clone, Args)]
pub struct SoakBench {
    /// Concurrent actor clients.
    #[arg(long, default_value_t = 32)]
    pub actors: usize,
    /// Seconds to measure (after the clients have registered).
    #[arg(long, default_value_t = 600.0)]
    pub seconds: f64,
    /// Steps per episode (batches of 64).
    #[arg(long, default_value_t = 192)]
    pub episode_steps: usize,
    /// SAC updates per inserted transition (the rate limiter's schedule; 1 = SAC's own).
    #[arg(long, default_value_t = 1.0)]
    pub updates_per_insert: f64,
    /// libtorch threads of the learner.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    pub json: bool,
}

/// Transitions per batch, as the actor worker sends them.
const BATCH: usize = 64;

/// What one client did.
#[derive(Debug, Default)]
struct ClientTally {
    /// Transitions the learner acknowledged as committed.
    committed: u64,
    /// Batches sent twice on purpose that the learner reported as duplicates.
    duplicates_ignored: u64,
    /// Seconds per `PushTransitions` stream (one episode).
    push_s: Vec<f64>,
    /// Seconds per `NextTask` call.
    next_task_s: Vec<f64>,
}

/// The run config of the soak: online SAC for ever, nothing else. The rate limiter holds the
/// clients back once the learner is [`TOLERANCE_UPDATES`] behind, so that after the first seconds
/// ingestion runs at the rate the updates allow (the default tolerance, 2,000, lets a first
/// burst dominate a short soak).
fn soak_config(args: &SoakBench) -> String {
    format!(
        "name = \"soak\"\n\
         [schedule]\ndemo_episodes = 0\ntotal_env_steps = 1000000000000\nsnapshot_interval_steps = 1000000000000\n\
         evaluate_initial_policy = false\nreference_controllers = []\nevaluation_cases = 0\n\
         [sac]\ngradient_steps_per_insert = {}\n\
         [rate_limiter]\ntolerance_updates = {TOLERANCE_UPDATES}\n\
         [service]\nlease_s = 30.0\n",
        args.updates_per_insert
    )
}

/// The soak's `rate_limiter.tolerance_updates`: about five episodes of updates.
const TOLERANCE_UPDATES: u64 = 1000;

/// Resident and peak resident memory of process `pid` in MiB (`/proc/<pid>/status`).
fn memory_mib(pid: u32) -> anyhow::Result<(f64, f64)> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .with_context(|| format!("reading /proc/{pid}/status"))?;
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|rest| rest.split_whitespace().next()?.parse::<f64>().ok())
            .map(|kib| kib / 1024.0)
            .with_context(|| format!("no {name} in /proc/{pid}/status"))
    };
    Ok((field("VmRSS:")?, field("VmHWM:")?))
}

/// The learner child: started with the soak config in `dir`, killed if dropped.
async fn start_learner(
    dir: &Path,
    args: &SoakBench,
) -> anyhow::Result<(Child, String, Lines<BufReader<ChildStdout>>)> {
    let config = dir.join("soak.toml");
    std::fs::write(&config, soak_config(args))?;
    let threads = args.threads.to_string();
    let runs = dir.join("runs");
    let (child, mut lines) = super::train_child(&config, &runs, &["--threads", &threads])?;
    while let Some(line) = lines.next_line().await? {
        if let Some(addr) = line.strip_prefix("listening on ") {
            return Ok((child, format!("http://{}", addr.trim()), lines));
        }
    }
    anyhow::bail!("the learner exited before listening")
}

/// The p-quantile of `values` (sorted in place), in milliseconds.
fn quantile_ms(values: &mut [f64], p: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let index = ((values.len() as f64 - 1.0) * p).round() as usize;
    values[index] * 1e3
}

/// One actor client until `deadline`: training episodes, each streamed and reported.
async fn client(
    endpoint: String,
    deadline: Instant,
    episode_steps: usize,
) -> anyhow::Result<ClientTally> {
    let (mut client, actor_id) = register(&endpoint).await?;
    let version = follow_weights(client.clone(), actor_id).await?;
    let mut tally = ClientTally::default();
    let batches = episode_steps.div_ceil(BATCH);
    while Instant::now() < deadline {
        let asked = Instant::now();
        let request = NextTaskRequest {
            actor_id,
            policy_version: *version.borrow(),
        };
        let reply = client.next_task(request).await?.into_inner();
        tally.next_task_s.push(asked.elapsed().as_secs_f64());
        let task = match reply.reply {
            Some(next_task_reply::Reply::Task(task)) => task,
            Some(next_task_reply::Reply::Wait(wait)) => {
                tokio::time::sleep(Duration::from_secs_f64(wait.retry_after_s)).await;
                continue;
            }
            _ => break,
        };
        let Some(task::Work::CollectTraining(_)) = task.work else {
            anyhow::bail!("the soak run handed out a task other than training: {task:?}");
        };
        let held = *version.borrow();
        let stream: Vec<TransitionBatch> = (0..batches)
            .map(|sequence| {
                let count = BATCH.min(episode_steps - sequence * BATCH);
                bench_batch(actor_id, task.task_id, sequence as u32, count, held)
            })
            // The first batch once more: a client re-sending after a broken stream.
            .chain(std::iter::once(bench_batch(
                actor_id,
                task.task_id,
                0,
                BATCH.min(episode_steps),
                held,
            )))
            .collect();
        let pushed = Instant::now();
        let summary = client
            .push_transitions(tokio_stream::iter(stream))
            .await?
            .into_inner();
        tally.push_s.push(pushed.elapsed().as_secs_f64());
        tally.duplicates_ignored += summary.batches_duplicate;
        let report = EpisodeReport {
            actor_id,
            task_id: task.task_id,
            policy_version: held,
            steps: episode_steps as u32,
            batches_sent: batches as u32,
            ..Default::default()
        };
        tally.committed += client
            .report_episode(report)
            .await?
            .into_inner()
            .transitions_committed;
    }
    Ok(tally)
}

/// Follows `WatchWeights` in the background; the newest version it has seen.
async fn follow_weights(
    mut client: LearnerClient<Channel>,
    actor_id: u64,
) -> anyhow::Result<tokio::sync::watch::Receiver<u64>> {
    let mut stream = client
        .watch_weights(WatchWeightsRequest { actor_id })
        .await?
        .into_inner();
    let (tx, rx) = tokio::sync::watch::channel(0);
    tokio::spawn(async move {
        while let Some(Ok(weights)) = stream.next().await {
            if tx.send(weights.version).is_err() {
                break;
            }
        }
    });
    Ok(rx)
}

/// The `key=value` numbers of a `run stopped:` line.
fn stop_fields(line: &str) -> std::collections::HashMap<String, u64> {
    line.split_whitespace()
        .filter_map(|kv| kv.split_once('='))
        .filter_map(|(k, v)| Some((k.to_string(), v.parse().ok()?)))
        .collect()
}

/// Runs `learner bench soak` and prints its figures.
pub async fn run(args: &SoakBench) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.actors >= 1 && args.episode_steps >= 1,
        "--actors and --episode-steps must be at least 1"
    );
    let dir = tempfile::tempdir()?;
    let (mut learner, endpoint, mut lines) = start_learner(dir.path(), args).await?;
    let pid = learner.id().context("learner pid")?;
    let mut status = LearnerClient::connect(endpoint.clone()).await?;
    let deadline = Instant::now() + Duration::from_secs_f64(args.seconds);
    let clients: Vec<_> = (0..args.actors)
        .map(|_| tokio::spawn(client(endpoint.clone(), deadline, args.episode_steps)))
        .collect();
    // The start figures once every client has registered and episodes flow.
    tokio::time::sleep(Duration::from_secs_f64((args.seconds / 10.0).min(5.0))).await;
    let (rss_start, _) = memory_mib(pid)?;
    let before = status.status(StatusRequest::default()).await?.into_inner();
    let started = Instant::now();
    let mut tallies = Vec::new();
    for handle in clients {
        tallies.push(handle.await.context("soak client")??);
    }
    let span = started.elapsed().as_secs_f64();
    let after = status.status(StatusRequest::default()).await?.into_inner();
    let (rss_end, rss_peak) = memory_mib(pid)?;
    drop(status);
    send_signal(pid, Signal::Terminate)?;
    let mut stopped = None;
    while let Some(line) = lines.next_line().await? {
        if line.starts_with("run stopped:") {
            stopped = Some(stop_fields(&line));
        }
    }
    learner.wait().await?;
    let stopped = stopped.context("the learner printed no `run stopped:` line")?;

    let acknowledged: u64 = tallies.iter().map(|t| t.committed).sum();
    let learner_transitions = stopped.get("transitions").copied().unwrap_or(0);
    let mut push: Vec<f64> = tallies.iter().flat_map(|t| t.push_s.clone()).collect();
    let mut next_task: Vec<f64> = tallies.iter().flat_map(|t| t.next_task_s.clone()).collect();
    let json = serde_json::json!({
        "bench": "soak",
        "actors": args.actors,
        "seconds": span,
        "episode_steps": args.episode_steps,
        "updates_per_insert": args.updates_per_insert,
        "transitions_per_s": (after.env_steps - before.env_steps) as f64 / span,
        "updates_per_s": (after.updates_done - before.updates_done) as f64 / span,
        "learner_rss_start_mib": rss_start,
        "learner_rss_end_mib": rss_end,
        "learner_rss_peak_mib": rss_peak,
        "push_transitions_p50_ms": quantile_ms(&mut push, 0.5),
        "push_transitions_p99_ms": quantile_ms(&mut push, 0.99),
        "next_task_p50_ms": quantile_ms(&mut next_task, 0.5),
        "next_task_p99_ms": quantile_ms(&mut next_task, 0.99),
        "episodes": push.len(),
        "transitions_acknowledged": acknowledged,
        "transitions_committed": learner_transitions,
        "env_steps": stopped.get("env_steps").copied().unwrap_or(0),
        "lost": acknowledged.saturating_sub(learner_transitions),
        "double_counted": learner_transitions.saturating_sub(acknowledged),
        "duplicates_ignored": tallies.iter().map(|t| t.duplicates_ignored).sum::<u64>(),
    });
    if args.json {
        println!("{json}");
    } else {
        println!("{}", serde_json::to_string_pretty(&json)?);
    }
    anyhow::ensure!(
        acknowledged == learner_transitions,
        "transitions lost or counted twice: clients were told {acknowledged}, the learner holds {learner_transitions}"
    );
    Ok(())
}
