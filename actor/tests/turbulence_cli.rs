//! `actor box generate` and `actor box stats --json` end to end, and their one-line errors.

use std::process::Command;

fn actor(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_actor"))
        .args(args)
        .output()
        .expect("actor runs")
}

#[test]
fn generate_then_stats_as_json() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path();
    let out = dir.to_str().unwrap();
    let gen = actor(&[
        "box",
        "generate",
        "--seed",
        "1",
        "--ti",
        "0.05",
        "--ws",
        "10",
        "--out",
        out,
        "--n",
        "128,16,8",
        "--scaling",
        "std",
    ]);
    assert!(
        gen.status.success(),
        "{}",
        String::from_utf8_lossy(&gen.stderr)
    );
    let stats = actor(&["box", "stats", out, "--json"]);
    assert!(
        stats.status.success(),
        "{}",
        String::from_utf8_lossy(&stats.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&stats.stdout).unwrap();
    assert_eq!(v["n"], serde_json::json!([128, 16, 8]));
    assert!((v["dx_m"][0].as_f64().unwrap() - 178.3 / 20.0).abs() < 1e-12);
    let std_u = v["std_ms"][0].as_f64().unwrap();
    assert!(
        (std_u - 0.5).abs() < 1e-5,
        "std scaling gives σ_u = 0.5 exactly: {std_u}"
    );
    assert!((v["ti"].as_f64().unwrap() - 0.05).abs() < 1e-6);
    for c in 0..3 {
        assert!(v["mean_ms"][c].as_f64().unwrap().abs() < 1e-5);
        assert!(v["std_ms"][c].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn bad_input_exits_with_code_2_and_one_line() {
    for args in [
        vec!["box", "stats", "/nonexistent/box"],
        vec![
            "box",
            "generate",
            "--seed",
            "1",
            "--out",
            "/tmp/unused-box",
            "--n",
            "127,8,8",
        ],
        vec![
            "box",
            "generate",
            "--seed",
            "1",
            "--out",
            "/tmp/unused-box",
            "--n",
            "128,8",
        ],
    ] {
        let o = actor(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.starts_with("error: ") && err.trim_end().lines().count() == 1,
            "{args:?}: {err}"
        );
    }
}
