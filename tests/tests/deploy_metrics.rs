//! `learner train --metrics-listen`: the Prometheus endpoint scraped throughout a real run. The
//! counters only rise, the rates are positive while training runs, and at the end every counter
//! equals the run's `run finished:` line; the evaluation gains of the last round are there per
//! controller (Greedy's is exactly 0, a check of the metric).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::proto::learner_client::LearnerClient;
use common::proto::{Capabilities, RegisterRequest};
use integration_tests::metrics::scrape;
use integration_tests::{finished_fields, scratch_dir, test_config, LearnerProcess};

type Samples = BTreeMap<String, f64>;

/// Registers an actor that never asks for work: at the end of the run the learner waits for it
/// (until it falls silent, one lease), which keeps the final metrics up for the last scrapes.
async fn register_silent_actor(endpoint: String) {
    let mut client = LearnerClient::connect(endpoint).await.expect("connect");
    client
        .register(RegisterRequest {
            actor_name: "silent".into(),
            protocol_version: 1,
            capabilities: Some(Capabilities {
                environments: 1,
                ..Default::default()
            }),
        })
        .await
        .expect("register");
}

#[test]
fn scraped_metrics_rise_during_the_run_and_match_its_summary() {
    let scratch = scratch_dir("metrics");
    let config = test_config("compose");
    let mut learner = LearnerProcess::train(
        &config,
        &scratch,
        &["--local-actors", "2", "--metrics-listen", "127.0.0.1:0"],
    );
    let line = learner
        .wait_for_line("metrics on ", Duration::from_secs(30))
        .expect("the metrics address");
    let addr = line["metrics on ".len()..].trim().parse().expect("address");
    tokio::runtime::Runtime::new()
        .unwrap()
        .block_on(register_silent_actor(learner.endpoint()));

    let samples: Arc<Mutex<Vec<Samples>>> = Arc::default();
    let done = Arc::new(AtomicBool::new(false));
    let scraper = {
        let (samples, done) = (samples.clone(), done.clone());
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                if let Some(sample) = scrape(addr) {
                    samples.lock().unwrap().push(sample);
                }
                std::thread::sleep(Duration::from_millis(250));
            }
        })
    };
    let line = learner
        .wait_for_line("run finished:", Duration::from_secs(300))
        .expect("the run finishes");
    let fields = finished_fields(&line);
    // The silent actor keeps the learner (and its metrics) up for one more lease (3 s).
    std::thread::sleep(Duration::from_millis(1500));
    done.store(true, Ordering::Relaxed);
    scraper.join().unwrap();
    let samples = samples.lock().unwrap().clone();

    let training: Vec<&Samples> = samples
        .iter()
        .filter(|s| s["windfarm_phase"] == 4.0)
        .collect();
    assert!(
        training.len() >= 3,
        "scraped {} times during training",
        training.len()
    );
    for counter in [
        "windfarm_env_steps_total",
        "windfarm_updates_total",
        "windfarm_transitions_total",
        "windfarm_episodes_total",
    ] {
        let values: Vec<f64> = samples.iter().map(|s| s[counter]).collect();
        assert!(
            values.windows(2).all(|w| w[0] <= w[1]),
            "{counter} never falls: {values:?}"
        );
        assert!(
            training.first().unwrap()[counter] < training.last().unwrap()[counter],
            "{counter} rises during training: {values:?}"
        );
    }
    assert!(
        training
            .iter()
            .any(|s| s["windfarm_update_rate_per_second"] > 0.0
                && s["windfarm_insert_rate_per_second"] > 0.0),
        "the rates are positive while training"
    );
    assert!(
        training
            .iter()
            .all(|s| s["windfarm_actors_connected"] >= 2.0),
        "the local actors are connected"
    );

    let last = samples.last().expect("a final scrape");
    assert_eq!(
        last["windfarm_phase"], 6.0,
        "the last scrape saw the finished run"
    );
    for (metric, field) in [
        ("windfarm_env_steps_total", "env_steps"),
        ("windfarm_updates_total", "updates"),
        ("windfarm_transitions_total", "transitions"),
        ("windfarm_episodes_total", "episodes"),
        ("windfarm_tasks_reissued_total", "tasks_reissued"),
        ("windfarm_batches_rejected_total", "batches_rejected"),
    ] {
        assert_eq!(
            last[metric], fields[field] as f64,
            "{metric} = the summary's {field}"
        );
    }
    let replay = last["windfarm_replay_size"];
    assert!(
        replay > 0.0 && replay <= fields["transitions"] as f64,
        "replay size {replay}"
    );
    // The policy is evaluated at every snapshot, the reference (Greedy) in the first round only.
    assert_eq!(
        last["windfarm_evaluation_snapshot_step{controller=\"policy\"}"],
        fields["env_steps"] as f64
    );
    assert_eq!(
        last["windfarm_evaluation_snapshot_step{controller=\"greedy\"}"],
        0.0
    );
    assert_eq!(
        last["windfarm_evaluation_gain_percent{controller=\"greedy\"}"],
        0.0
    );
    assert!(last.contains_key("windfarm_evaluation_gain_percent{controller=\"policy\"}"));
    assert!(last.contains_key("windfarm_staleness_mean"));
    assert!(last["windfarm_policy_version"] >= 1.0);
}
