//! DAgger's labelling rounds in a whole run (`[pretrain.dagger]`): the label files and the rounds
//! grow as configured, the pretrained policy is published after them, a labelling episode whose
//! actor vanishes mid-episode is re-issued and lands once, and a run stopped during the rounds
//! and resumed gives what the uninterrupted run gives.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::demos::DemoSet;
use common::proto::Capabilities;
use integration_tests::rogue::vanish_mid_episode;
use integration_tests::{
    csv_rows, finished_fields, scratch_dir, test_config, LearnerProcess, Signal,
};

const RUN_LIMIT: Duration = Duration::from_secs(240);
const ROUNDS: u64 = 2;
const EPISODES_PER_ROUND: usize = 6;

/// The deterministic tiny run with two DAgger rounds of six labelling episodes, as a config file
/// in `dir`.
fn dagger_config(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(test_config("tiny-deterministic"))
        .unwrap()
        .replace("name = \"det\"", "name = \"dagger\"")
        .replace(
            "[pretrain.policy]",
            &format!(
                "[pretrain.dagger]\nrounds = {ROUNDS}\nepisodes_per_round = {EPISODES_PER_ROUND}\n\n[pretrain.policy]"
            ),
        );
    let path = dir.join("dagger.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// What two runs must share: the demonstrations, every round's labels, `dagger.csv` and
/// `eval.csv`.
fn outputs(run: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = vec![
        "demos/demos.bin".to_string(),
        "dagger.csv".into(),
        "eval.csv".into(),
    ];
    files.extend((1..=ROUNDS).map(|k| format!("demos/dagger_round_{k}.bin")));
    files
        .into_iter()
        .map(|name| {
            let bytes = std::fs::read(run.join(&name))
                .unwrap_or_else(|e| panic!("{}: {e}", run.join(&name).display()));
            (name, bytes)
        })
        .collect()
}

/// Runs `learner ARGS --listen 127.0.0.1:0` in `dir` to its end; returns the finish line's fields.
fn train_to_end(dir: &Path, args: &[&str]) -> std::collections::HashMap<String, u64> {
    integration_tests::learner_run_to_end(dir, args, RUN_LIMIT)
}

/// Waits until `path` exists.
fn wait_for_file(path: &Path) {
    let deadline = Instant::now() + RUN_LIMIT;
    while !path.is_file() {
        assert!(
            Instant::now() < deadline,
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn labelling_rounds_survive_a_vanished_actor_and_a_stop_and_give_the_uninterrupted_run() {
    let whole = scratch_dir("dagger-whole");
    let config_path = dagger_config(&whole);
    let config = config_path.to_str().unwrap();
    let fields = tokio::task::spawn_blocking({
        let whole = whole.to_path_buf();
        let config = config.to_string();
        move || {
            train_to_end(
                &whole,
                &["train", "--config", &config, "--local-actors", "1"],
            )
        }
    })
    .await
    .unwrap();
    assert!(fields["env_steps"] >= 400, "{fields:?}");
    let want = outputs(&whole.join("runs").join("dagger"));
    let run = whole.join("runs").join("dagger");
    for round in 1..=ROUNDS {
        let labels = DemoSet::read(&run.join(format!("demos/dagger_round_{round}.bin"))).unwrap();
        assert_eq!(labels.episodes.len(), EPISODES_PER_ROUND, "round {round}");
    }
    let rounds = csv_rows(&run.join("dagger.csv"));
    let versions: Vec<&str> = rounds.iter().map(|r| r[1].as_str()).collect();
    assert_eq!(
        versions,
        ["1", "2"],
        "round k labels the policy published as version k"
    );
    let shares: Vec<&str> = rounds.iter().map(|r| r[2].as_str()).collect();
    assert_eq!(shares, ["0.5", "0.25"]);
    let step_0 = csv_rows(&run.join("eval.csv"))
        .into_iter()
        .find(|r| r[0] == "0" && r[1] == "policy")
        .unwrap();
    assert_eq!(
        step_0[2], "3",
        "the pretrained policy comes after the two rounds' versions"
    );

    // Again, with a client that takes a labelling episode and vanishes, and a stop in round 2.
    let dir = scratch_dir("dagger-stopped");
    let config_path = dagger_config(&dir);
    let mut learner = LearnerProcess::train(&config_path, &dir, &["--local-actors", "1"]);
    let run = dir.join("runs").join("dagger");
    let demos = run.join("demos").join("demos.bin");
    let waited = demos.clone();
    tokio::task::spawn_blocking(move || wait_for_file(&waited))
        .await
        .unwrap();
    let labeller = Capabilities {
        environments: 1,
        runs_policy: true,
        can_collect_expert: true,
        ..Default::default()
    };
    let abandoned = tokio::time::timeout(
        RUN_LIMIT,
        vanish_mid_episode(learner.endpoint(), labeller, 1),
    )
    .await
    .expect("the vanishing client got a task");
    assert!(
        matches!(
            abandoned.work,
            Some(common::proto::task::Work::CollectLabels(_))
        ),
        "{abandoned:?}"
    );
    let first_round = run.join("demos").join("dagger_round_1.bin");
    tokio::task::spawn_blocking(move || wait_for_file(&first_round))
        .await
        .unwrap();
    learner.signal(Signal::Terminate);
    let (stopped, mut learner) = learner
        .wait_for_line_async("run stopped:", Duration::from_secs(60))
        .await;
    let stopped = finished_fields(&stopped.expect("the learner reports its stop"));
    assert!(stopped["tasks_reissued"] >= 1, "{stopped:?}");
    assert_eq!(stopped["env_steps"], 0, "stopped before online training");
    learner.wait_exit(Duration::from_secs(30));
    assert!(
        !run.join("demos/dagger_round_2.bin").exists(),
        "the stop landed in round 2"
    );
    let (run_arg, cwd) = (run.to_str().unwrap().to_string(), dir.to_path_buf());
    tokio::task::spawn_blocking(move || {
        train_to_end(
            &cwd,
            &["train", "--resume", &run_arg, "--local-actors", "2"],
        )
    })
    .await
    .unwrap();
    let got = outputs(&run);
    for ((name, want), (_, got)) in want.iter().zip(&got) {
        assert!(want == got, "{name} differs from the uninterrupted run's");
    }
}
