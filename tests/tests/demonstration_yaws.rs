//! `[pretrain] initial_yaw_range_deg`: a run's demonstration episodes start from yaws drawn in that
//! range (wide starts show the expert's way back); online episodes keep the environment's range
//! (`sample_training`, unit-tested in `actor/src/env/conditions.rs`).

use std::time::Duration;

use common::demos::DemoSet;
use integration_tests::{finished_fields, scratch_dir, test_config, LearnerProcess};

/// Index of turbine `t`'s `yaw_now` in the default observation (6 features per turbine).
fn yaw_now(t: usize) -> usize {
    6 * t + 4
}

#[test]
fn demonstrations_start_from_the_pretraining_yaw_range() {
    let dir = scratch_dir("demo-yaws");
    let text = std::fs::read_to_string(test_config("tiny")).unwrap()
        + "\n[pretrain]\ninitial_yaw_range_deg = [-45.0, 45.0]\n";
    let config = dir.join("wide.toml");
    std::fs::write(&config, text).unwrap();
    let mut learner = LearnerProcess::train(&config, &dir, &["--local-actors", "1"]);
    let line = learner
        .wait_for_line("run finished:", Duration::from_secs(240))
        .expect("the run finished");
    assert!(finished_fields(&line)["env_steps"] >= 150);
    let demos = DemoSet::read(&dir.join("runs/tiny/demos/demos.bin")).unwrap();
    let obs_dim = demos.obs_dim;
    // Observed yaws are normalised by the ±45° yaw bounds: ±15° is ±1/3.
    let first_yaws: Vec<f32> = demos
        .episodes
        .iter()
        .flat_map(|e| (0..4).map(move |t| e.obs[yaw_now(t)]))
        .collect();
    assert_eq!(first_yaws.len(), 12, "3 episodes × 4 turbines");
    let beyond = first_yaws
        .iter()
        .filter(|y| y.abs() > 1.0 / 3.0 + 1e-3)
        .count();
    assert!(beyond >= 2, "wide starts: {first_yaws:?}");
    assert_eq!(obs_dim, 24);
}
