//! Throughput measurements behind `learner bench …` and the criterion benchmark `benches/sac.rs`.
//!
//! * `learner bench sac --batch 256 --threads 1 --json`: SAC updates per second on synthetic data
//!   (obs 24, action 4 by default: the 2×2 farm's sizes), key `updates_per_s`; with
//!   `--population P` also a population of P agents updated together, key `agent_updates_per_s`
//!   (P × its updates per second), measured in the same run as the single agent.
//! * `learner bench bc --episodes 50 --threads 1 --json`: policy behaviour-cloning epochs per
//!   second on synthetic demonstrations of ~178 steps per episode, key `epochs_per_s`.
//! * `learner bench ingest`, `learner bench fanout` ([`runtime`]) and `learner bench soak`
//!   ([`soak`]): the runtime over loopback gRPC.
//! * `learner bench schedule` ([`schedule`]): end-to-end online updates/s of the quick config,
//!   free-running and deterministic, with 1, 2 and 4 local actors.

pub mod runtime;
pub mod schedule;
pub mod soak;

use std::time::{Duration, Instant};

use anyhow::Result;
use clap::{Args, Subcommand};
use common::demos::DemoSet;
use common::transitions::{StepEnd, Transitions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::trainer::bc::{pretrain_policy, PolicyBcConfig};
use crate::trainer::replay::{ReplayBuffer, ReplayConfig};
use crate::trainer::sac::{Sac, SacConfig, UpdatePlan};
use crate::trainer::torch_setup;

/// What `learner bench` measures.
#[derive(Debug, Subcommand)]
pub enum BenchTarget {
    /// SAC gradient updates per second.
    Sac(SacBench),
    /// Policy behaviour-cloning epochs per second.
    Bc(BcBench),
    /// Transitions per second ingested over loopback gRPC.
    Ingest(crate::bench::runtime::IngestBench),
    /// Weight broadcast latency to many subscribers.
    Fanout(crate::bench::runtime::FanoutBench),
    /// Load and soak: many actor clients against a real learner (child process) on loopback.
    Soak(crate::bench::soak::SoakBench),
    /// Whole-run online updates/s, free-running and deterministic, with 1, 2 and 4 local actors.
    Schedule(crate::bench::schedule::ScheduleBench),
}

/// Options of `learner bench sac`.
#[derive(Debug, Clone, Args)]
pub struct SacBench {
    /// Transitions per update.
    #[arg(long, default_value_t = 256)]
    pub batch: usize,
    /// libtorch intra-op threads.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Observation dimension.
    #[arg(long, default_value_t = 24)]
    pub obs_dim: usize,
    /// Action dimension.
    #[arg(long, default_value_t = 4)]
    pub act_dim: usize,
    /// Seconds to measure (after a short warm-up).
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// Run on CUDA when available.
    #[arg(long)]
    pub cuda: bool,
    /// Also measure a population of this many agents trained by one learner (1: the single agent
    /// only).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub population: u16,
    /// Print one JSON object instead of a sentence.
    #[arg(long)]
    pub json: bool,
}

/// Options of `learner bench bc`.
#[derive(Debug, Clone, Args)]
pub struct BcBench {
    /// Demonstration episodes.
    #[arg(long, default_value_t = 50)]
    pub episodes: usize,
    /// Steps per episode.
    #[arg(long, default_value_t = 178)]
    pub steps: usize,
    /// libtorch intra-op threads.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Epochs to time.
    #[arg(long, default_value_t = 5)]
    pub epochs: usize,
    /// Print one JSON object instead of a sentence.
    #[arg(long)]
    pub json: bool,
}

/// `learner train --config CONFIG --runs-dir RUNS --listen 127.0.0.1:0 EXTRA…` (this binary) as a
/// child process with warnings-only logs, its stdout piped and read back as lines, killed if
/// dropped.
pub(crate) fn train_child(
    config: &std::path::Path,
    runs: &std::path::Path,
    extra: &[&str],
) -> Result<(
    tokio::process::Child,
    tokio::io::Lines<tokio::io::BufReader<tokio::process::ChildStdout>>,
)> {
    use anyhow::Context;
    use tokio::io::AsyncBufReadExt;
    let mut child = tokio::process::Command::new(std::env::current_exe()?)
        .arg("train")
        .arg("--config")
        .arg(config)
        .arg("--runs-dir")
        .arg(runs)
        .args(["--listen", "127.0.0.1:0"])
        .args(extra)
        .env("RUST_LOG", "warn")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .context("starting the learner")?;
    let stdout = child.stdout.take().context("learner stdout")?;
    Ok((child, tokio::io::BufReader::new(stdout).lines()))
}

/// Runs a `learner bench` sub-command and prints its figure.
pub async fn run(target: &BenchTarget) -> Result<()> {
    match target {
        BenchTarget::Sac(args) => {
            let rate = sac_updates_per_s(args, 1);
            let device = if args.cuda && tch::Cuda::is_available() {
                "cuda"
            } else {
                "cpu"
            };
            let mut json = serde_json::json!({"bench": "sac", "batch": args.batch, "threads": args.threads,
                "obs_dim": args.obs_dim, "act_dim": args.act_dim, "device": device, "updates_per_s": rate.updates_per_s,
                "updates_per_cpu_s": rate.updates_per_cpu_s});
            let sentence = format!(
                "SAC: {:.1} updates/s, {:.1} per CPU-second (batch {}, {} thread(s), {device})",
                rate.updates_per_s, rate.updates_per_cpu_s, args.batch, args.threads
            );
            let members = usize::from(args.population);
            let population = (members > 1).then(|| sac_updates_per_s(args, members));
            if let Some(pop) = &population {
                json["population"] = members.into();
                json["population_updates_per_s"] = pop.updates_per_s.into();
                json["agent_updates_per_s"] = (pop.updates_per_s * members as f64).into();
                json["agent_updates_per_cpu_s"] = (pop.updates_per_cpu_s * members as f64).into();
            }
            if args.json {
                println!("{json}");
            } else {
                println!("{sentence}");
                if let Some(pop) = population {
                    println!(
                        "SAC population of {members}: {:.1} agent-updates/s ({:.1} updates/s of the whole population), {:.2}x one agent alone",
                        pop.updates_per_s * members as f64,
                        pop.updates_per_s,
                        pop.updates_per_s * members as f64 / rate.updates_per_s
                    );
                }
            }
        }
        BenchTarget::Bc(args) => {
            let rate = bc_epochs_per_s(args)?;
            let steps = args.episodes * args.steps;
            if args.json {
                println!(
                    "{}",
                    serde_json::json!({"bench": "bc", "episodes": args.episodes, "steps": steps, "threads": args.threads, "epochs_per_s": rate})
                );
            } else {
                println!(
                    "BC policy: {rate:.2} epochs/s ({steps} steps, {} thread(s))",
                    args.threads
                );
            }
        }
        BenchTarget::Ingest(args) => crate::bench::runtime::run_ingest(args).await?,
        BenchTarget::Soak(args) => crate::bench::soak::run(args).await?,
        BenchTarget::Fanout(args) => crate::bench::runtime::run_fanout(args).await?,
        BenchTarget::Schedule(args) => crate::bench::schedule::run(args).await?,
    }
    Ok(())
}

/// Measures SAC updates per second of a population of `members` agents (1: a single agent), each
/// with its own buffer of random transitions; one update updates every member.
pub fn sac_updates_per_s(args: &SacBench, members: usize) -> SacRate {
    torch_setup::set_threads(args.threads);
    let device = torch_setup::device(args.cuda);
    let mut replays: Vec<ReplayBuffer> = (0..members as u64)
        .map(|seed| synthetic_replay(args.obs_dim, args.act_dim, 10_000, 1 + seed))
        .collect();
    let config = SacConfig {
        batch_size: args.batch,
        ..SacConfig::default()
    };
    let seeds: Vec<u64> = (0..members as u64).collect();
    let mut sac = Sac::population(config, &seeds, args.obs_dim, args.act_dim, device);
    let mut update = |sac: &mut Sac| {
        let mut batch = replays[0].sample(args.batch).expect("buffer is full");
        for replay in &mut replays[1..] {
            let rows = replay.sample(args.batch).expect("buffer is full");
            batch.append(&rows).expect("same dimensions");
        }
        sac.update_members(&batch, &UpdatePlan::FULL);
    };
    for _ in 0..10 {
        update(&mut sac);
    }
    let budget = Duration::from_secs_f64(args.seconds);
    let (start, cpu_start) = (Instant::now(), process_cpu_s());
    let mut updates = 0u64;
    while start.elapsed() < budget {
        update(&mut sac);
        updates += 1;
    }
    SacRate {
        updates_per_s: updates as f64 / start.elapsed().as_secs_f64(),
        updates_per_cpu_s: updates as f64 / (process_cpu_s() - cpu_start),
    }
}

/// SAC throughput per wall-clock second and per CPU-second of the process (all threads).
#[derive(Debug, Clone, Copy)]
pub struct SacRate {
    /// Updates per wall-clock second.
    pub updates_per_s: f64,
    /// Updates per second of CPU time used by the process: the figure that does not depend on how
    /// busy the machine is (with one thread), and the one the SB3 reference was measured in.
    pub updates_per_cpu_s: f64,
}

/// User plus system CPU time of this process so far, in seconds.
fn process_cpu_s() -> f64 {
    // SAFETY: getrusage only writes into the zero-initialised struct we pass.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut usage);
        usage
    };
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    seconds(usage.ru_utime) + seconds(usage.ru_stime)
}

/// Measures policy behaviour-cloning epochs per second (paper settings, early stopping disabled).
pub fn bc_epochs_per_s(args: &BcBench) -> Result<f64> {
    torch_setup::set_threads(args.threads);
    let demos = synthetic_demos(args.episodes, args.steps, 24, 4, 2);
    let mut sac = Sac::new(SacConfig::default(), 24, 4, tch::Device::Cpu);
    let config = PolicyBcConfig {
        max_epochs: args.epochs,
        patience: usize::MAX,
        ..PolicyBcConfig::default()
    };
    let start = Instant::now();
    let report = pretrain_policy(&mut sac.policy, &demos, &config, tch::Device::Cpu, &|| true)?;
    Ok(report.curve.train.len() as f64 / start.elapsed().as_secs_f64())
}

/// A full replay buffer of `rows` random transitions (uniform observations and actions in [-1, 1]).
pub fn synthetic_replay(obs_dim: usize, act_dim: usize, rows: usize, seed: u64) -> ReplayBuffer {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut uniform = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect() };
    let batch = Transitions {
        obs_dim,
        act_dim,
        obs: uniform(rows * obs_dim),
        actions: uniform(rows * act_dim),
        rewards: uniform(rows),
        next_obs: uniform(rows * obs_dim),
        terminal: vec![0.0; rows],
        truncated: vec![0.0; rows],
    };
    let mut replay = ReplayBuffer::new(
        ReplayConfig {
            capacity: rows,
            ..ReplayConfig::default()
        },
        obs_dim,
        act_dim,
    );
    replay.insert(&batch).expect("well-formed synthetic batch");
    replay
}

/// Demonstrations of a fixed linear-tanh expert `a = tanh(K s)` on random observations, truncated
/// after `steps`; the reward is `−|a|²`.
pub fn synthetic_demos(
    episodes: usize,
    steps: usize,
    obs_dim: usize,
    act_dim: usize,
    seed: u64,
) -> DemoSet {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let gain: Vec<f32> = (0..obs_dim * act_dim)
        .map(|_| rng.gen_range(-0.5..0.5))
        .collect();
    let mut set = DemoSet {
        obs_dim,
        act_dim,
        episodes: Vec::with_capacity(episodes),
    };
    for _ in 0..episodes {
        let mut episode = Transitions::with_capacity(obs_dim, act_dim, steps);
        let mut s: Vec<f32> = (0..obs_dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
        for t in 0..steps {
            let a: Vec<f32> = gain
                .chunks(obs_dim)
                .map(|row| row.iter().zip(&s).map(|(k, x)| k * x).sum::<f32>().tanh())
                .collect();
            let next: Vec<f32> = (0..obs_dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let reward = -a.iter().map(|v| v * v).sum::<f32>();
            episode.push(&s, &a, reward, &next, StepEnd::time_limit(t + 1 == steps));
            s = next;
        }
        set.episodes.push(episode);
    }
    set
}
