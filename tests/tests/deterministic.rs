//! Deterministic mode and branching with real processes on loopback (docs/runtime.md,
//! "Deterministic mode"; docs/training.md, "Reproducible probes and branching"): the same seed gives the same run,
//! byte for byte in every file but the wall-clock rates, with one actor or three, with an actor
//! that vanishes mid-episode, across a SIGTERM and `--resume`, and through `--branch-from`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::proto::Capabilities;
use integration_tests::rogue::vanish_mid_episode;
use integration_tests::{
    finished_fields, run_bounded, scratch_dir, test_config, workspace_binary, ActorProcess,
    LearnerProcess, Signal,
};

const RUN_LIMIT: Duration = Duration::from_secs(240);

/// What a run leaves that must not depend on its actors: the CSV files (the metrics without
/// their two wall-clock rate columns), the evaluation series, and every file of every checkpoint
/// but `run_state.toml` (which records how the checkpoint came about).
#[derive(Debug, PartialEq)]
struct Outputs {
    files: BTreeMap<String, Vec<u8>>,
    metrics: Vec<String>,
}

fn outputs(run: &Path) -> Outputs {
    let mut files = BTreeMap::new();
    for name in [
        "eval.csv",
        "training.csv",
        "pretrain_policy.csv",
        "pretrain_critic.csv",
    ] {
        files.insert(name.to_string(), read(&run.join(name)));
    }
    for folder in ["evaluation", "checkpoints"] {
        for path in walk(&run.join(folder)) {
            let relative = path.strip_prefix(run).unwrap().display().to_string();
            if !relative.ends_with("run_state.toml") && !relative.ends_with("latest") {
                files.insert(relative, read(&path));
            }
        }
    }
    let text = String::from_utf8(read(&run.join("metrics.csv"))).unwrap();
    let metrics = text
        .lines()
        .map(|line| {
            let fields: Vec<&str> = line.split(',').collect();
            assert_eq!(fields.len(), 10, "metrics.csv has ten columns: {line}");
            fields[..8].join(",")
        })
        .collect();
    Outputs { files, metrics }
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.is_dir() {
            found.extend(walk(&path));
        } else {
            found.push(path);
        }
    }
    found
}

/// Asserts that `got` equals `want`, naming the first file that differs.
fn assert_same(want: &Outputs, got: &Outputs, what: &str) {
    assert_eq!(want.metrics, got.metrics, "{what}: metrics.csv differs");
    let names: Vec<&String> = want.files.keys().chain(got.files.keys()).collect();
    for name in names {
        assert!(
            want.files.get(name) == got.files.get(name),
            "{what}: {name} differs (or is missing on one side)"
        );
    }
}

/// `learner train ARGS --listen 127.0.0.1:0` in `dir`, run to its end; the "run finished:" fields.
fn train_to_end(dir: &Path, args: &[&str]) -> std::collections::HashMap<String, u64> {
    integration_tests::learner_run_to_end(dir, args, RUN_LIMIT)
}

/// The reference: the deterministic tiny run with one local actor, in `dir/runs/det`.
fn reference(dir: &Path) -> PathBuf {
    let config = test_config("tiny-deterministic");
    let fields = train_to_end(
        dir,
        &[
            "train",
            "--config",
            config.to_str().unwrap(),
            "--local-actors",
            "1",
        ],
    );
    assert!(fields["env_steps"] >= 400, "{fields:?}");
    dir.join("runs").join("det")
}

/// `learner train --branch-from FROM --name NAME --set S... --local-actors ACTORS` in `dir`, run
/// to its end.
fn branch(dir: &Path, from: &str, name: &str, sets: &[&str], actors: &str) {
    let mut args = vec![
        "train",
        "--branch-from",
        from,
        "--name",
        name,
        "--local-actors",
        actors,
    ];
    for set in sets {
        args.extend(["--set", set]);
    }
    train_to_end(dir, &args);
}

/// The run's newest checkpoint folder name once it is past `step_0`.
fn checkpoint_past_start(run: &Path) -> Option<String> {
    let latest = std::fs::read_to_string(run.join("checkpoints").join("latest")).ok()?;
    let name = latest.trim().to_string();
    (name != "step_0").then_some(name)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_actor_or_three_and_one_that_vanishes_mid_episode_give_the_same_run() {
    let one = scratch_dir("det-one");
    let want = outputs(&reference(&one));
    let three = scratch_dir("det-three");
    let config = test_config("tiny-deterministic");
    let learner = LearnerProcess::train(&config, &three, &[]);
    let endpoint = learner.endpoint();
    // A client that takes one training episode, sends a part of it and vanishes: the task is
    // re-issued when its lease ends, and the schedule waits for that round meanwhile.
    let training_only = Capabilities {
        environments: 1,
        runs_policy: true,
        ..Default::default()
    };
    let doomed = tokio::spawn(vanish_mid_episode(endpoint.clone(), training_only, 1));
    let _actors: Vec<ActorProcess> = (0..3)
        .map(|i| ActorProcess::start(&endpoint, &format!("det-{i}")))
        .collect();
    let abandoned = tokio::time::timeout(RUN_LIMIT, doomed)
        .await
        .expect("the vanishing client got a task")
        .expect("the vanishing client ran");
    assert!(
        matches!(
            abandoned.work,
            Some(common::proto::task::Work::CollectTraining(_))
        ),
        "{abandoned:?}"
    );
    let (line, mut learner) = learner
        .wait_for_line_async("run finished:", RUN_LIMIT)
        .await;
    let fields = finished_fields(&line.expect("the run finished"));
    assert!(fields["tasks_reissued"] >= 1, "{fields:?}");
    learner.wait_exit(Duration::from_secs(30));
    assert_same(
        &want,
        &outputs(&three.join("runs").join("det")),
        "three actors",
    );
}

#[test]
fn a_run_stopped_with_sigterm_and_resumed_equals_the_uninterrupted_run() {
    let whole = scratch_dir("det-whole");
    let want = outputs(&reference(&whole));
    let dir = scratch_dir("det-stopped");
    let config = test_config("tiny-deterministic");
    let mut learner = LearnerProcess::train(&config, &dir, &["--local-actors", "2"]);
    let run = dir.join("runs").join("det");
    let deadline = Instant::now() + RUN_LIMIT;
    while checkpoint_past_start(&run).is_none() {
        assert!(Instant::now() < deadline, "no snapshot past step 0");
        std::thread::sleep(Duration::from_millis(5));
    }
    learner.signal(Signal::Terminate);
    let stopped = learner
        .wait_for_line("run stopped:", Duration::from_secs(60))
        .expect("the learner reports its stop");
    assert!(
        finished_fields(&stopped)["env_steps"] < 400,
        "the stop landed mid-run: {stopped}"
    );
    learner.wait_exit(Duration::from_secs(30));
    let run_arg = run.to_str().unwrap().to_string();
    train_to_end(
        &dir,
        &["train", "--resume", &run_arg, "--local-actors", "3"],
    );
    let mut got = outputs(&run);
    // The resumed run may hold the stop's checkpoint besides the uninterrupted run's.
    let folder = |name: &String| name.split('/').take(2).collect::<Vec<_>>().join("/");
    let extra: std::collections::BTreeSet<String> = got
        .files
        .keys()
        .filter(|name| name.starts_with("checkpoints/") && !want.files.contains_key(*name))
        .map(folder)
        .collect();
    assert!(
        extra.len() <= 1,
        "only the stop's checkpoint is new: {extra:?}"
    );
    got.files.retain(|name, _| !extra.contains(&folder(name)));
    assert_same(&want, &got, "stopped and resumed");
}

#[test]
fn a_branch_without_changes_continues_as_its_parent_did_and_one_with_a_change_differs() {
    let dir = scratch_dir("det-branch");
    let parent = reference(&dir);
    let want = outputs(&parent);
    let first = want
        .files
        .keys()
        .filter_map(|k| k.strip_prefix("checkpoints/")?.split('/').next())
        .find(|name| *name != "step_0")
        .expect("a snapshot past step 0")
        .to_string();
    let from = parent.join("checkpoints").join(&first);
    let from = from.to_str().unwrap();
    branch(&dir, from, "same", &[], "2");
    let same = dir.join("runs").join("same");
    let mut parent_after = outputs(&parent);
    // The branch holds the parent's checkpoints from the branch point on, not those before it.
    let before = |name: &String| name.starts_with("checkpoints/") && !same.join(name).exists();
    parent_after.files.retain(|name, _| !before(name));
    assert_same(&parent_after, &outputs(&same), "branch without --set");
    let same_config = std::fs::read_to_string(same.join("config.toml")).unwrap();
    let table: toml::Table = same_config.parse().unwrap();
    let point = table["branch"].as_table().expect("[branch] recorded");
    assert_eq!(point["checkpoint"].as_str(), Some(first.as_str()));
    assert!(point["parent"].as_str().unwrap().ends_with("det"));

    let sets = ["finetune.bc_weight=0.5", "finetune.bc_decay_updates=1000"];
    branch(&dir, from, "changed", &sets, "1");
    let changed = outputs(&dir.join("runs").join("changed"));
    let updates: u64 = point["updates"].as_integer().unwrap() as u64;
    let upto = |rows: &[String]| -> Vec<String> {
        rows.iter()
            .filter(|r| {
                r.split(',')
                    .next()
                    .unwrap()
                    .parse::<u64>()
                    .map_or(true, |u| u <= updates)
            })
            .cloned()
            .collect()
    };
    assert_eq!(
        upto(&want.metrics),
        upto(&changed.metrics),
        "the rows before the branch point"
    );
    assert_ne!(
        want.metrics, changed.metrics,
        "bc_weight = 0.5 changes the updates after it"
    );

    let refused = run_bounded(
        workspace_binary("learner").to_str().unwrap(),
        &[
            "train",
            "--branch-from",
            from,
            "--name",
            "refused",
            "--set",
            "sac.hidden_sizes=[8]",
            "--runs-dir",
            dir.join("runs").to_str().unwrap(),
        ],
        &[],
        Duration::from_secs(60),
    );
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && stderr.contains("--set sac.hidden_sizes"),
        "{stderr}"
    );
    assert!(
        !dir.join("runs").join("refused").exists(),
        "a refused branch leaves no folder"
    );
}
