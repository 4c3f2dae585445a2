//! Throughput of the runtime itself, over real loopback sockets:
//!
//! * `learner bench ingest`: transitions per second accepted by `PushTransitions` and committed by
//!   `ReportEpisode` (the path of every training step), from several concurrent client streams;
//! * `learner bench fanout`: latency from publishing a policy of the paper's size (24 → 256 → 256 →
//!   2 × 4) until every one of N `WatchWeights` subscribers has received it.
//!
//! Both start their own server on 127.0.0.1 and stop it when done.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Args;
use common::env_config::EnvConfig;
use common::policy::{encode_weights, NamedTensor};
use common::proto::learner_client::LearnerClient;
use common::proto::{
    next_task_reply, Capabilities, EpisodeReport, NextTaskRequest, RegisterRequest,
    TransitionBatch, WatchWeightsRequest,
};
use tokio_stream::StreamExt;

use crate::service::counters::RunCounters;
use crate::service::rate_limiter::RateLimiter;
use crate::service::state::RunEvent;
use crate::service::state::{RunDescription, SharedState};
use crate::service::task_board::{AgentTag, WorkItem};
use crate::service::{Handle, ServiceOptions, PROTOCOL_VERSION};
use crate::trainer::sac::SacConfig;
use common::shutdown::Shutdown;

/// Options of `learner bench ingest`.
#[derive(Debug, Clone, Args)]
pub struct IngestBench {
    /// Concurrent client streams.
    #[arg(long, default_value_t = 4)]
    pub clients: usize,
    /// Transitions per batch.
    #[arg(long, default_value_t = 256)]
    pub batch: usize,
    /// Batches per task (one stream per task).
    #[arg(long, default_value_t = 16)]
    pub batches_per_task: usize,
    /// Seconds to measure.
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
    /// Print one JSON object instead of a sentence.
    #[arg(long)]
    pub json: bool,
}

/// Options of `learner bench fanout`.
#[derive(Debug, Clone, Args)]
pub struct FanoutBench {
    /// Subscribers.
    #[arg(long, default_value_t = 16)]
    pub subscribers: usize,
    /// Versions published (the latency is their mean).
    #[arg(long, default_value_t = 20)]
    pub versions: u64,
    /// Print one JSON object instead of a sentence.
    #[arg(long)]
    pub json: bool,
}

/// A service on a free loopback port: its state, its endpoint and the thread that stands in for
/// the orchestrator (it takes the committed episodes away).
struct BenchServer {
    state: Arc<SharedState>,
    endpoint: String,
    service: Handle,
    inbox_thread: tokio::task::JoinHandle<()>,
}

impl BenchServer {
    async fn start() -> anyhow::Result<Self> {
        let env = EnvConfig::default();
        let run = RunDescription::new(&env, "bench".into(), 0, Duration::from_secs(600));
        let limiter = Arc::new(RateLimiter::new(
            SacConfig::default().update_schedule(),
            &Default::default(),
        ));
        let (state, inbox) = SharedState::new(run, RunCounters::new(), vec![limiter]);
        let service =
            crate::service::start(state.clone(), ServiceOptions::loopback(), &Shutdown::new())
                .await?;
        let inbox_thread = tokio::task::spawn_blocking(move || inbox.expire_until_shutdown());
        Ok(Self {
            state,
            endpoint: format!("http://{}", service.addr),
            service,
            inbox_thread,
        })
    }

    /// Stops the server and ends the inbox thread.
    async fn close(self) -> anyhow::Result<()> {
        self.service.stop().await?;
        self.state.send_event(RunEvent::ShutdownRequested);
        self.inbox_thread.await.context("bench inbox thread")
    }
}

/// Connects to `endpoint` and registers one synthetic actor; the client and its id.
pub(crate) async fn register(
    endpoint: &str,
) -> anyhow::Result<(LearnerClient<tonic::transport::Channel>, u64)> {
    let mut client = LearnerClient::connect(endpoint.to_string()).await?;
    let reply = client
        .register(RegisterRequest {
            actor_name: "bench".into(),
            protocol_version: PROTOCOL_VERSION,
            capabilities: Some(Capabilities {
                environments: 1,
                can_collect_expert: true,
                runs_policy: true,
                ..Default::default()
            }),
        })
        .await?
        .into_inner();
    Ok((client, reply.actor_id))
}

/// Transitions per second through `PushTransitions` + `ReportEpisode`.
pub async fn ingest(args: &IngestBench) -> anyhow::Result<f64> {
    let server = BenchServer::start().await?;
    let (state, endpoint) = (server.state.clone(), server.endpoint.clone());
    let deadline = Instant::now() + Duration::from_secs_f64(args.seconds);
    let started = Instant::now();
    let mut clients = Vec::new();
    for _ in 0..args.clients {
        let (mut client, actor_id) = register(&endpoint).await?;
        let state = state.clone();
        let (batch_size, batches) = (args.batch, args.batches_per_task);
        clients.push(tokio::spawn(async move {
            let mut committed = 0u64;
            while Instant::now() < deadline {
                state.enqueue([WorkItem::expert(AgentTag::default(), 0)]);
                let next = client
                    .next_task(NextTaskRequest {
                        actor_id,
                        policy_version: 0,
                    })
                    .await?
                    .into_inner();
                let Some(next_task_reply::Reply::Task(task)) = next.reply else {
                    continue;
                };
                let stream = tokio_stream::iter((0..batches).map(move |sequence| {
                    bench_batch(actor_id, task.task_id, sequence as u32, batch_size, 0)
                }));
                client.push_transitions(stream).await?;
                let report = EpisodeReport {
                    actor_id,
                    task_id: task.task_id,
                    steps: (batches * batch_size) as u32,
                    batches_sent: batches as u32,
                    ..Default::default()
                };
                committed += client
                    .report_episode(report)
                    .await?
                    .into_inner()
                    .transitions_committed;
            }
            anyhow::Ok(committed)
        }));
    }
    let mut total = 0;
    for client in clients {
        total += client.await.context("bench client")??;
    }
    let rate = total as f64 / started.elapsed().as_secs_f64();
    server.close().await?;
    Ok(rate)
}

/// A valid batch of `count` synthetic transitions (obs 24, action 4) chosen by `policy_version`.
pub(crate) fn bench_batch(
    actor_id: u64,
    task_id: u64,
    sequence: u32,
    count: usize,
    policy_version: u64,
) -> TransitionBatch {
    TransitionBatch {
        actor_id,
        task_id,
        policy_version,
        sequence,
        observation_dim: 24,
        action_dim: 4,
        count: count as u32,
        observations: vec![0.1; count * 24],
        actions: vec![0.2; count * 4],
        rewards: vec![0.01; count],
        next_observations: vec![0.1; count * 24],
        truncated: vec![false; count],
        terminal: vec![false; count],
        agent: 0,
    }
}

/// The paper's policy network (24 → 256 → 256 → 4 mean and 4 log-std) as weight bytes.
fn paper_policy_bytes() -> Vec<u8> {
    let tensor = |name: &str, shape: Vec<usize>| NamedTensor {
        name: name.into(),
        data: vec![0.01; shape.iter().product()],
        shape,
    };
    encode_weights(&[
        tensor("hidden.0.weight", vec![256, 24]),
        tensor("hidden.0.bias", vec![256]),
        tensor("hidden.1.weight", vec![256, 256]),
        tensor("hidden.1.bias", vec![256]),
        tensor("mean.weight", vec![4, 256]),
        tensor("mean.bias", vec![4]),
        tensor("log_std.weight", vec![4, 256]),
        tensor("log_std.bias", vec![4]),
        tensor("log_std_bounds", vec![2]),
    ])
}

/// Mean seconds from publishing a version until all subscribers have it.
pub async fn fanout(args: &FanoutBench) -> anyhow::Result<f64> {
    let server = BenchServer::start().await?;
    let (state, endpoint) = (&server.state, server.endpoint.as_str());
    let bytes = paper_policy_bytes();
    state.agents[0].weights.publish(1, 0, bytes.clone());
    let (seen_tx, mut seen_rx) = tokio::sync::mpsc::unbounded_channel::<(u64, Instant)>();
    for _ in 0..args.subscribers {
        let (mut client, actor_id) = register(endpoint).await?;
        let seen = seen_tx.clone();
        let mut stream = client
            .watch_weights(WatchWeightsRequest { actor_id })
            .await?
            .into_inner();
        tokio::spawn(async move {
            while let Some(Ok(weights)) = stream.next().await {
                if seen.send((weights.version, Instant::now())).is_err() {
                    break;
                }
            }
        });
    }
    // Everyone holds version 1 before the measurement starts.
    for _ in 0..args.subscribers {
        seen_rx.recv().await.context("subscriber lost")?;
    }
    let mut total = Duration::ZERO;
    for version in 2..2 + args.versions {
        let published = Instant::now();
        state.agents[0].weights.publish(version, 0, bytes.clone());
        let mut received = 0;
        let mut last = published;
        while received < args.subscribers {
            let (v, at) = seen_rx.recv().await.context("subscriber lost")?;
            if v == version {
                received += 1;
                last = last.max(at);
            }
        }
        total += last - published;
    }
    server.close().await?;
    Ok(total.as_secs_f64() / args.versions as f64)
}

/// Runs `learner bench ingest`.
pub async fn run_ingest(args: &IngestBench) -> anyhow::Result<()> {
    let rate = ingest(args).await?;
    if args.json {
        let json = serde_json::json!({"bench": "ingest", "clients": args.clients, "batch": args.batch,
            "transitions_per_s": rate});
        println!("{json}");
    } else {
        println!(
            "ingest: {rate:.0} transitions/s over loopback ({} client streams, batches of {})",
            args.clients, args.batch
        );
    }
    Ok(())
}

/// Runs `learner bench fanout`.
pub async fn run_fanout(args: &FanoutBench) -> anyhow::Result<()> {
    let latency_s = fanout(args).await?;
    if args.json {
        let json = serde_json::json!({"bench": "fanout", "subscribers": args.subscribers,
            "latency_ms": latency_s * 1e3});
        println!("{json}");
    } else {
        println!(
            "fan-out: {:.2} ms until all {} subscribers hold a new policy of the paper's size",
            latency_s * 1e3,
            args.subscribers
        );
    }
    Ok(())
}
