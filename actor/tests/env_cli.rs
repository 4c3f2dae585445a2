//! The `actor episode` and `actor demos` commands, run as real processes.

use std::path::Path;
use std::process::Command;

use common::demos::DemoSet;
use common::env_config::EnvConfig;

fn actor(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_actor"))
        .args(args)
        .output()
        .expect("actor runs")
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn episode_reports_json_csv_and_plot() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let (csv, png) = (dir.join("run.csv"), dir.join("run.png"));
    let out = actor(&[
        "episode",
        "--controller",
        "constant",
        "--yaw",
        "0",
        "--ws",
        "9",
        "--wd",
        "272",
        "--box",
        "uniform",
        "--duration",
        "300",
        "--baseline",
        "zero",
        "--no-added-turbulence",
        "--json",
        "--out",
        path(&csv),
        "--plot",
        path(&png),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Zero yaw on both farms in identical inflow: no gain at all.
    assert_eq!(report["gain_pct"], 0.0);
    assert_eq!(report["steps"], 30);
    assert_eq!(report["baseline"], "zero");
    let agent = report["mean_agent_power_w"].as_f64().unwrap();
    assert!(agent > 1e6 && agent == report["mean_baseline_power_w"].as_f64().unwrap());
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 31);
    assert!(lines[0].starts_with("step,time_s,reward,gain_pct,agent_farm_power_w"));
    assert_eq!(lines[1].split(',').count(), 6 + 3 * 4);
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
}

#[test]
fn bad_episode_arguments_fail_with_exit_code_2() {
    let out = actor(&["episode", "--controller", "policy", "--box", "uniform"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--policy"), "{err}");
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let cfg = dir.join("env.toml");
    std::fs::write(&cfg, "[yaw]\nmax_step_deg = -1.0\n").unwrap();
    let out = actor(&["episode", "--box", "uniform", "--config", path(&cfg)]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("yaw.max_step_deg") && err.contains("env.toml"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

#[test]
fn demos_are_written_in_the_common_format_with_episode_boundaries() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = actor(&[
        "demos",
        "--episodes",
        "2",
        "--out",
        path(dir),
        "--box-n",
        "256,32,16",
        "--no-added-turbulence",
        "--seed",
        "4",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let set = DemoSet::read(&dir.join("demos.bin")).unwrap();
    assert_eq!((set.obs_dim, set.act_dim, set.episodes.len()), (24, 4, 2));
    let config = EnvConfig::from_file(&dir.join("env.toml")).unwrap();
    // The recorded config carries the command-line box size, everything else is the default.
    let mut expected = EnvConfig::default();
    expected.boxes.grid_points = [256, 32, 16];
    assert_eq!(config, expected);
    for e in &set.episodes {
        let n = e.len();
        assert!(n > 100, "{n} steps");
        assert!(e.truncated[n - 1] == 1.0 && e.truncated[..n - 1].iter().all(|&t| t == 0.0));
        // s' of one step is s of the next.
        for t in 0..n - 1 {
            assert_eq!(
                e.next_obs[t * 24..(t + 1) * 24],
                e.obs[(t + 1) * 24..(t + 2) * 24]
            );
        }
        assert!(e.actions.iter().all(|a| (-1.0..=1.0).contains(a)));
        // The expert steers: some actions are non-zero.
        assert!(e.actions.iter().any(|a| a.abs() > 0.5));
    }
    let table = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    assert_eq!(table.lines().count(), 3);
}
