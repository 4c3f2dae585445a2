//! `learner bench schedule`: what deterministic mode costs. Whole `learner train` runs of the
//! embedded quick config (online phase only: no demonstrations, no evaluation rounds), free-running
//! and deterministic, with 1, 2 and 4 local actors, one after the other in one invocation, so that
//! the ratios compare runs on the same machine at the same time. The figure of each run is the
//! `online_updates_per_s` of its `run finished:` line (gradient updates over the online phase's
//! wall-clock time); the headline is deterministic ÷ free with 2 local actors.

use std::path::Path;

use anyhow::Context;
use clap::Args;

use crate::records::config::RunConfig;

/// Options of `learner bench schedule`.
#[derive(Debug, Clone, Args)]
pub struct ScheduleBench {
    /// Online environment steps of each run.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Local actor counts to measure, each in both modes.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4")]
    pub actors: Vec<usize>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The quick config cut to its online phase, in mode `deterministic`.
fn bench_config(steps: u64, deterministic: bool) -> String {
    let mut config = RunConfig::quick();
    config.name = format!(
        "bench-{}",
        if deterministic {
            "deterministic"
        } else {
            "free"
        }
    );
    let s = &mut config.schedule;
    s.demo_episodes = 0;
    s.total_env_steps = steps;
    s.evaluation_cases = Some(0);
    s.evaluate_initial_policy = false;
    s.snapshot_steps = Vec::new();
    s.snapshot_interval_steps = steps;
    s.deterministic = deterministic;
    config.to_toml_string()
}

/// One run: its online updates per second.
async fn updates_per_s(
    dir: &Path,
    steps: u64,
    deterministic: bool,
    actors: usize,
) -> anyhow::Result<f64> {
    let config = dir.join(format!("bench-{deterministic}-{actors}.toml"));
    std::fs::write(&config, bench_config(steps, deterministic))?;
    let runs = dir.join(format!("runs-{deterministic}-{actors}"));
    let actors = actors.to_string();
    let (mut child, mut lines) = super::train_child(&config, &runs, &["--local-actors", &actors])?;
    let mut rate = None;
    while let Some(line) = lines.next_line().await? {
        if let Some(fields) = line.strip_prefix("run finished:") {
            rate = fields
                .split_whitespace()
                .find_map(|kv| kv.strip_prefix("online_updates_per_s="))
                .and_then(|v| v.parse::<f64>().ok());
        }
    }
    let status = child.wait().await?;
    anyhow::ensure!(status.success(), "the bench run exited with {status}");
    rate.context("the bench run printed no online_updates_per_s")
}

/// Runs `learner bench schedule` and prints its figures.
pub async fn run(args: &ScheduleBench) -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let mut rows = Vec::new();
    for &actors in &args.actors {
        let free = updates_per_s(dir.path(), args.steps, false, actors).await?;
        let deterministic = updates_per_s(dir.path(), args.steps, true, actors).await?;
        if !args.json {
            println!(
                "{actors} local actor(s): free {free:.1} updates/s, deterministic {deterministic:.1} updates/s ({:.0} %)",
                100.0 * deterministic / free
            );
        }
        rows.push(
            serde_json::json!({"actors": actors, "free_updates_per_s": free,
            "deterministic_updates_per_s": deterministic, "ratio": deterministic / free}),
        );
    }
    let two = rows
        .iter()
        .find(|r| r["actors"] == 2)
        .map(|r| r["ratio"].clone());
    if args.json {
        println!(
            "{}",
            serde_json::json!({"bench": "schedule", "steps": args.steps, "runs": rows, "ratio_2_actors": two})
        );
    } else if let Some(ratio) = two.and_then(|r| r.as_f64()) {
        println!("deterministic / free with 2 local actors: {ratio:.2} (goal: at least 0.90)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bench_config_is_the_quick_one_cut_to_its_online_phase() {
        let config = RunConfig::from_toml_str(&bench_config(300, true), "bench").unwrap();
        assert!(config.schedule.deterministic);
        assert_eq!(config.schedule.demo_episodes, 0);
        assert_eq!(config.schedule.evaluation_cases, Some(0));
        assert_eq!(config.schedule.total_env_steps, 300);
        assert_eq!(config.sac, RunConfig::quick().sac);
    }
}
