//! The `actor simulate` and `actor flow` command lines, run as real processes.

use std::process::Command;

fn actor(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_actor"))
        .args(args)
        .output()
        .expect("actor runs")
}

#[test]
fn simulate_reports_mean_powers_as_json_and_writes_the_time_series() {
    let csv_dir = tempfile::tempdir().unwrap();
    let csv = csv_dir.path().join("dwm_ts.csv");
    let out = actor(&[
        "simulate",
        "--inflow",
        "uniform",
        "--no-added-turbulence",
        "--ws",
        "10",
        "--wd",
        "270",
        "--duration",
        "600",
        "--spin-up",
        "300",
        "--yaw",
        "20,0,20,0",
        "--json",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let turbines = summary["turbines"].as_array().unwrap();
    assert_eq!(turbines.len(), 4);
    let power = |i: usize| turbines[i]["mean_power_w"].as_f64().unwrap();
    assert!(
        power(1) < power(0) && power(3) < power(2),
        "rear turbines stand in the wakes"
    );
    let total: f64 = (0..4).map(power).sum();
    assert!((summary["mean_farm_power_w"].as_f64().unwrap() - total).abs() < 1.0);
    let series = std::fs::read_to_string(&csv).unwrap();
    assert!(series.starts_with("t_s,farm_power_w,power_0_w"));
    assert_eq!(series.lines().count(), 1 + 120);
}

#[test]
fn bad_yaw_lists_are_refused_with_exit_code_2() {
    let out = actor(&["simulate", "--inflow", "uniform", "--yaw", "10,0"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--yaw: 2 angles given for 4 turbines"),
        "{stderr}"
    );
}

#[test]
fn flow_writes_a_png_snapshot() {
    let png_dir = tempfile::tempdir().unwrap();
    let png = png_dir.path().join("dwm_flow_cli.png");
    let out = actor(&[
        "flow",
        "--inflow",
        "noise",
        "--no-added-turbulence",
        "--ws",
        "12",
        "--wd",
        "275",
        "--yaw",
        "16,0,16,0",
        "--t",
        "300",
        "--cell",
        "20",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}
