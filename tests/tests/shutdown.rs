//! Stopping for real, with real processes: SIGTERM or SIGINT to `learner train` writes a stop
//! checkpoint (replay buffer included) and exits 0 within 10 s, its local actors with it; `--resume`
//! then finishes the run with exact counts. A stop during pretraining or an evaluation round ends
//! as quickly; SIGTERM to `actor work` abandons its episode, exits 0 within 5 s, and the task goes
//! to another actor without anything counted twice.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::demos::DemoSet;
use common::proto::learner_client::LearnerClient;
use common::proto::{Phase, StatusReply, StatusRequest};
use integration_tests::{
    eventually, finished_fields, scratch_dir, test_config, ActorProcess, LearnerProcess, Signal,
};

/// How long `learner train` may take to stop after SIGTERM / SIGINT.
const LEARNER_STOP: Duration = Duration::from_secs(10);
/// How long `actor work` may take to stop after SIGTERM.
const ACTOR_STOP: Duration = Duration::from_secs(5);
const RUN_LIMIT: Duration = Duration::from_secs(300);

/// `learner train` with `args` in `dir`, on a free loopback port, with two local actors.
fn with_local_actors(dir: &Path, args: &[&str]) -> LearnerProcess {
    let mut all = args.to_vec();
    all.extend(["--listen", "127.0.0.1:0", "--local-actors", "2"]);
    LearnerProcess::start_with(&all, Some(dir))
}

/// `tests/configs/tiny.toml` with `edit` applied, written into `dir`.
fn tiny_with(dir: &Path, name: &str, edit: impl FnOnce(&mut toml::Table)) -> PathBuf {
    let text = std::fs::read_to_string(test_config("tiny")).unwrap();
    let mut config: toml::Table = text.parse().unwrap();
    edit(&mut config);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, toml::to_string(&config).unwrap()).unwrap();
    path
}

/// The sub-table at `path` (created if absent).
fn table<'a>(config: &'a mut toml::Table, path: &[&str]) -> &'a mut toml::Table {
    path.iter().fold(config, |t, key| {
        t.entry(key.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()))
            .as_table_mut()
            .unwrap()
    })
}

fn read_toml(path: &Path) -> toml::Table {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.parse().unwrap()
}

fn int(table: &toml::Table, key: &str) -> u64 {
    table[key].as_integer().unwrap_or_else(|| panic!("{key}")) as u64
}

async fn status(endpoint: &str) -> Option<StatusReply> {
    let mut client = LearnerClient::connect(endpoint.to_string()).await.ok()?;
    let reply = client.status(StatusRequest::default()).await.ok()?;
    Some(reply.into_inner())
}

/// Waits until the learner's `Status` satisfies `condition`.
async fn wait_for_status(endpoint: &str, what: &str, condition: impl Fn(&StatusReply) -> bool) {
    let endpoint = endpoint.to_string();
    let condition = &condition;
    eventually(RUN_LIMIT, what, || {
        let endpoint = endpoint.clone();
        async move { status(&endpoint).await.is_some_and(|s| condition(&s)) }
    })
    .await;
}

/// Sends `signal` to the learner and checks that it stops cleanly in time, its actors with it;
/// returns its "run stopped:" line and the line's numeric fields.
fn stop_learner(
    mut learner: LearnerProcess,
    signal: Signal,
) -> (String, std::collections::HashMap<String, u64>) {
    let sent = Instant::now();
    learner.signal(signal);
    let exit = learner.wait_exit(LEARNER_STOP).unwrap_or_else(|| {
        panic!("the learner did not stop within {LEARNER_STOP:?} of {signal:?}")
    });
    let took = sent.elapsed();
    assert!(
        exit.success(),
        "the learner exited with {exit} after {signal:?}"
    );
    assert!(
        !learner.group_alive(),
        "an actor process outlived the learner"
    );
    let line = learner
        .wait_for_line("run stopped:", Duration::from_secs(1))
        .expect("no \"run stopped:\" line");
    println!("{signal:?}: stopped in {:.2} s: {line}", took.as_secs_f64());
    let fields = finished_fields(&line);
    (line, fields)
}

/// `(snapshot_step, controller, case)` of every `eval.csv` row; panics on a repeated one.
fn evaluation_rows(run: &Path) -> Vec<(u64, String)> {
    let text = std::fs::read_to_string(run.join("eval.csv")).unwrap();
    let mut seen = HashSet::new();
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        let key = (
            fields[0].to_string(),
            fields[1].to_string(),
            fields[3].to_string(),
        );
        assert!(seen.insert(key.clone()), "evaluation row repeated: {key:?}");
        rows.push((fields[0].parse().unwrap(), fields[1].to_string()));
    }
    rows
}

fn checkpoint_dir(run: &Path) -> Option<PathBuf> {
    let latest = std::fs::read_to_string(run.join("checkpoints").join("latest")).ok()?;
    Some(run.join("checkpoints").join(latest.trim()))
}

/// A run of `total` steps with snapshots every 500, stopped by `signal` during online training
/// and resumed to its end.
async fn stop_mid_training_and_resume(name: &str, signal: Signal, total: u64) {
    let dir = scratch_dir(name);
    let config = tiny_with(&dir, name, |c| {
        table(c, &["schedule"]).insert("total_env_steps".into(), (total as i64).into());
        table(c, &["schedule"]).insert("snapshot_interval_steps".into(), 500.into());
    });
    let learner = with_local_actors(&dir, &["train", "--config", config.to_str().unwrap()]);
    let endpoint = learner.endpoint();
    wait_for_status(&endpoint, "online training never got going", |s| {
        s.phase == Phase::Training as i32 && s.transitions_received >= 250
    })
    .await;
    let (line, stopped) = stop_learner(learner, signal);
    let run = dir.join("runs").join("tiny");

    // The stop checkpoint holds everything committed: the online steps in the replay buffer, and
    // with the demonstrations on disk that is every transition this process took in.
    let steps = stopped["env_steps"];
    assert!(steps > 0 && steps < total, "{stopped:?}");
    let demos = DemoSet::read(&run.join("demos").join("demos.bin")).unwrap();
    assert_eq!(stopped["transitions"], demos.steps() as u64 + steps);
    let checkpoint = checkpoint_dir(&run).expect("a stop checkpoint");
    assert_eq!(
        checkpoint,
        run.join("checkpoints").join(format!("step_{steps}"))
    );
    assert!(line.contains(&format!("checkpoint=step_{steps}")), "{line}");
    let state = read_toml(&checkpoint.join("run_state.toml"));
    // A stop checkpoint, or (if the signal fell into a snapshot's evaluation round) that snapshot,
    // whose round is then still owed.
    let round_owed =
        state.get("evaluated_snapshot").and_then(|v| v.as_integer()) != Some(steps as i64);
    assert!(
        state["interrupted"].as_bool() == Some(true) || round_owed,
        "{state:?}"
    );
    assert_eq!(int(&state, "env_steps"), steps);
    let manifest = read_toml(&checkpoint.join("manifest.toml"));
    assert_eq!(int(manifest["replay"].as_table().unwrap(), "len"), steps);
    assert_eq!(int(&manifest, "updates_done"), stopped["updates"]);

    let resumed = with_local_actors(&dir, &["train", "--resume", run.to_str().unwrap()]);
    let (line, mut resumed) = resumed
        .wait_for_line_async("run finished:", RUN_LIMIT)
        .await;
    let finished = finished_fields(&line.expect("the resumed run did not finish"));
    assert!(finished["env_steps"] >= total, "{finished:?}");
    // Nothing lost, nothing twice: the resumed process committed exactly the steps it added.
    assert_eq!(finished["transitions"], finished["env_steps"] - steps);
    assert!(finished["updates"] >= stopped["updates"]);
    // The initial round once, then one round per snapshot that fell due: none skipped or repeated.
    let rows = evaluation_rows(&run);
    assert_eq!(rows.iter().filter(|(step, _)| *step == 0).count(), 2);
    let snapshots: HashSet<u64> = rows.iter().map(|(s, _)| *s).filter(|s| *s > 0).collect();
    assert_eq!(snapshots.len() as u64, total / 500, "{snapshots:?}");
    assert!(snapshots.contains(&finished["env_steps"]));
    for step in &snapshots {
        assert!(run
            .join("checkpoints")
            .join(format!("step_{step}"))
            .is_dir());
    }
    assert!(resumed
        .wait_exit(Duration::from_secs(30))
        .expect("learner exits")
        .success());
    std::fs::remove_dir_all(dir).unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_mid_training_checkpoints_and_resume_finishes_with_exact_counts() {
    stop_mid_training_and_resume("sigterm-training", Signal::Terminate, 1500).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigint_mid_training_checkpoints_and_resume_finishes_with_exact_counts() {
    stop_mid_training_and_resume("sigint-training", Signal::Interrupt, 1000).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stops_in_pretraining_and_in_an_evaluation_round_end_quickly_and_resume() {
    let dir = scratch_dir("stop-phases");
    // Pretraining that would go on for ever, and evaluation episodes ten times longer than tiny's.
    let config = tiny_with(&dir, "phases", |c| {
        let policy = table(c, &["pretrain", "policy"]);
        policy.insert("max_epochs".into(), 1_000_000.into());
        policy.insert("patience".into(), 1_000_000.into());
        table(c, &["env", "timing"]).insert("evaluation_duration_s".into(), 2000.0.into());
    });
    let start = |args: &[&str]| with_local_actors(&dir, args);
    let run = dir.join("runs").join("tiny");
    let resume = ["train", "--resume", run.to_str().unwrap()];

    // 1. Stopped in pretraining: only the demonstrations are kept.
    let learner = start(&["train", "--config", config.to_str().unwrap()]);
    wait_for_status(&learner.endpoint(), "pretraining never started", |s| {
        s.phase == Phase::Pretraining as i32
    })
    .await;
    let (line, stopped) = stop_learner(learner, Signal::Terminate);
    assert!(line.contains("checkpoint=none"), "{line}");
    assert!(
        checkpoint_dir(&run).is_none(),
        "no checkpoint before pretraining finished"
    );
    let demos_path = run.join("demos").join("demos.bin");
    let demos = DemoSet::read(&demos_path).expect("the demonstrations are kept");
    assert_eq!(stopped["transitions"], demos.steps() as u64);
    let demos_written = std::fs::metadata(&demos_path).unwrap().modified().unwrap();

    // 2. Resumed from the demonstrations (with a pretraining that ends), stopped in the initial
    // evaluation round: the step-0 snapshot stays the newest checkpoint, its round owed, and the
    // unfinished round left no rows.
    let run_config = run.join("config.toml");
    let mut saved = read_toml(&run_config);
    table(&mut saved, &["pretrain", "policy"]).insert("max_epochs".into(), 5.into());
    std::fs::write(&run_config, toml::to_string(&saved).unwrap()).unwrap();
    let learner = start(&resume);
    wait_for_status(
        &learner.endpoint(),
        "the evaluation round never started",
        |s| s.phase == Phase::Evaluation as i32,
    )
    .await;
    let (line, stopped) = stop_learner(learner, Signal::Terminate);
    assert!(line.contains("checkpoint=step_0"), "{line}");
    assert_eq!(
        stopped["transitions"], 0,
        "no demonstrations collected again"
    );
    assert_eq!(stopped["env_steps"], 0);
    let checkpoint = checkpoint_dir(&run).expect("the step-0 snapshot");
    assert!(checkpoint.ends_with("step_0"), "{}", checkpoint.display());
    let state = read_toml(&checkpoint.join("run_state.toml"));
    assert_ne!(
        state.get("interrupted").and_then(|v| v.as_bool()),
        Some(true)
    );
    assert!(
        state.get("evaluated_snapshot").is_none(),
        "the round did not finish"
    );
    assert!(
        evaluation_rows(&run).is_empty(),
        "{:?}",
        evaluation_rows(&run)
    );

    // 3. Resumed again: the initial round in full, then the run to its end.
    let learner = start(&resume);
    let (line, mut learner) = learner
        .wait_for_line_async("run finished:", RUN_LIMIT)
        .await;
    let finished = finished_fields(&line.expect("the resumed run did not finish"));
    assert!(finished["env_steps"] >= 150, "{finished:?}");
    assert_eq!(finished["transitions"], finished["env_steps"]);
    let rows = evaluation_rows(&run);
    assert_eq!(rows.iter().filter(|(step, _)| *step == 0).count(), 2);
    let snapshots: HashSet<u64> = rows.iter().map(|(s, _)| *s).filter(|s| *s > 0).collect();
    // The first snapshot lands at the first episode boundary past 75 steps, possibly past 150.
    assert!(snapshots.contains(&finished["env_steps"]), "{snapshots:?}");
    for step in &snapshots {
        assert!(run
            .join("checkpoints")
            .join(format!("step_{step}"))
            .is_dir());
    }
    assert_eq!(
        std::fs::metadata(&demos_path).unwrap().modified().unwrap(),
        demos_written,
        "demonstrations are not collected again"
    );
    assert!(learner
        .wait_exit(Duration::from_secs(30))
        .expect("learner exits")
        .success());
    std::fs::remove_dir_all(dir).unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_actor_stopped_mid_episode_exits_in_time_and_its_task_goes_to_another() {
    let dir = scratch_dir("actor-sigterm");
    // One demonstration episode of about 2,600 steps (1–10 ms each, by the machine's load).
    let config = tiny_with(&dir, "long-episode", |c| {
        table(c, &["schedule"]).insert("demo_episodes".into(), 1.into());
        table(c, &["env", "timing"]).insert("episode_flow_passes".into(), 200.0.into());
    });
    let learner = LearnerProcess::train(&config, &dir, &[]);
    let endpoint = learner.endpoint();
    // Its own box cache, so that the test sees when its turbulence box is ready.
    let boxes = dir.join("boxes");
    let mut first = ActorProcess::start_with_env(
        &endpoint,
        "stopped-mid-episode",
        &[("WINDFARM_BOX_CACHE", boxes.to_str().unwrap())],
    );
    wait_for_status(&endpoint, "the first actor never registered", |s| {
        s.actors_registered == 1 && s.phase == Phase::Demonstrations as i32
    })
    .await;
    // It leases the only task at once, generates its box, then steps the episode: stopped a moment
    // after the box is there, it is in the middle of the episode, far from its end.
    eventually(RUN_LIMIT, "the first actor's box never appeared", || {
        let ready = std::fs::read_dir(&boxes).is_ok_and(|entries| {
            entries
                .filter_map(Result::ok)
                .any(|e| e.file_name().to_string_lossy().starts_with("mann-"))
        });
        async move { ready }
    })
    .await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    let sent = Instant::now();
    first.terminate();
    let exit = first
        .wait_exit(ACTOR_STOP)
        .unwrap_or_else(|| panic!("the actor did not stop within {ACTOR_STOP:?} of SIGTERM"));
    let took = sent.elapsed();
    println!("actor stopped in {:.2} s", took.as_secs_f64());
    assert!(exit.success(), "the actor exited with {exit}");
    // Well before the worker's exit deadline: the episode itself was abandoned between two steps.
    assert!(took < Duration::from_secs(3), "took {took:?}");
    let after_stop = status(&endpoint).await.unwrap();
    assert_eq!(
        after_stop.episodes_completed, 0,
        "the episode was abandoned"
    );
    assert_eq!(after_stop.transitions_received, 0);

    let _second = ActorProcess::start_with_env(
        &endpoint,
        "takes-over",
        &[("WINDFARM_BOX_CACHE", boxes.to_str().unwrap())],
    );
    let demos_path = dir
        .join("runs")
        .join("tiny")
        .join("demos")
        .join("demos.bin");
    eventually(
        RUN_LIMIT,
        "the re-issued demonstration never completed",
        || {
            let ready = demos_path.is_file();
            async move { ready }
        },
    )
    .await;
    let demos = DemoSet::read(&demos_path).unwrap();
    assert_eq!(demos.episodes.len(), 1);
    assert!(
        demos.steps() > 2000,
        "a long episode: {} steps",
        demos.steps()
    );
    let done = status(&endpoint).await.unwrap();
    assert_eq!(
        done.tasks_reissued, 1,
        "the abandoned lease was re-issued once"
    );
    // The second actor's episode only: the first one's staged batches never count.
    assert_eq!(done.transitions_received, demos.steps() as u64);
    drop(learner);
    std::fs::remove_dir_all(dir).unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stop_during_a_long_burst_of_updates_is_not_held_up_by_it() {
    let dir = scratch_dir("stop-burst");
    // 200 updates per committed step on wide networks: the first episode alone makes thousands
    // of updates due at once, tens of seconds of work.
    let config = tiny_with(&dir, "burst", |c| {
        let sac = table(c, &["sac"]);
        sac.insert("hidden_sizes".into(), vec![256, 256].into());
        sac.insert("learning_starts".into(), 1.into());
        sac.insert("gradient_steps_per_insert".into(), 200.0.into());
        table(c, &["schedule"]).insert("evaluate_initial_policy".into(), false.into());
    });
    let learner = with_local_actors(&dir, &["train", "--config", config.to_str().unwrap()]);
    wait_for_status(&learner.endpoint(), "the updates never started", |s| {
        s.phase == Phase::Training as i32 && s.updates_done >= 50
    })
    .await;
    let (line, stopped) = stop_learner(learner, Signal::Terminate);
    // Stopped in the middle of the burst, and its state saved as it was.
    let due = stopped["env_steps"] * 200;
    assert!(stopped["updates"] < due, "{line}");
    let checkpoint = checkpoint_dir(&dir.join("runs").join("tiny")).expect("a stop checkpoint");
    let manifest = read_toml(&checkpoint.join("manifest.toml"));
    assert_eq!(int(&manifest, "updates_done"), stopped["updates"]);
    std::fs::remove_dir_all(dir).unwrap();
}
