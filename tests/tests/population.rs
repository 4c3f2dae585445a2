//! `learner train --population`: one learner and one actor pool training three agents (different
//! seeds and demonstration levels), each in its own run folder, killed between snapshots and
//! resumed together; and a population of runs that differ in a setting is refused.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use integration_tests::{
    checkpoint_state, csv_rows, finished_fields, run_bounded, scratch_dir, test_config,
    workspace_binary, LearnerProcess,
};

const RUN_LIMIT: Duration = Duration::from_secs(300);

/// Writes `runs/<name>/config.toml`: the tiny run, longer, with `seed` and `demos` episodes.
fn run_folder(root: &Path, name: &str, seed: u64, demos: u64, extra: &str) -> PathBuf {
    let tiny = std::fs::read_to_string(test_config("tiny")).unwrap();
    let config = tiny
        .replace("name = \"tiny\"", &format!("name = \"{name}\""))
        .replace("seed = 3", &format!("seed = {seed}"))
        .replace("demo_episodes = 3", &format!("demo_episodes = {demos}"))
        .replace("total_env_steps = 150", "total_env_steps = 1200")
        .replace(
            "snapshot_interval_steps = 75",
            "snapshot_steps = [0, 150, 600]",
        );
    let folder = root.join("runs").join(name);
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("config.toml"), config + extra).unwrap();
    folder
}

fn train_population(cwd: &Path, folders: &[PathBuf]) -> LearnerProcess {
    let mut args = vec!["train", "--listen", "127.0.0.1:0", "--local-actors", "2"];
    args.push("--population");
    args.extend(folders.iter().map(|f| f.to_str().unwrap()));
    LearnerProcess::start_with(&args, Some(cwd))
}

/// The policy's mean gain per snapshot step, from a run's `eval.csv`.
fn policy_rounds(run: &Path) -> BTreeMap<u64, usize> {
    let mut rounds = BTreeMap::new();
    for row in csv_rows(&run.join("eval.csv")) {
        if row[1] == "policy" {
            *rounds.entry(row[0].parse().unwrap()).or_default() += 1;
        }
    }
    rounds
}

#[test]
fn a_population_trains_each_agent_into_its_own_folder_and_resumes_together() {
    let dir = scratch_dir("population");
    let folders = vec![
        run_folder(&dir, "pop-medium", 3, 3, ""),
        run_folder(&dir, "pop-none", 4, 0, ""),
        run_folder(&dir, "pop-small", 5, 2, ""),
    ];
    let mut first = train_population(&dir, &folders);
    // Kill it once every agent has a checkpoint past the step-0 snapshot.
    let deadline = Instant::now() + RUN_LIMIT;
    let at_kill: Vec<(u64, u64)> = loop {
        let states: Vec<_> = folders.iter().map(|f| checkpoint_state(f)).collect();
        if states.iter().all(|s| s.is_some_and(|(steps, _)| steps > 0)) {
            break states.into_iter().map(Option::unwrap).collect();
        }
        assert!(Instant::now() < deadline, "no checkpoints past step 0");
        std::thread::sleep(Duration::from_millis(100));
    };
    first.kill_group();
    // The agents' checkpoints were written together: one update count.
    assert!(
        at_kill.iter().all(|&(_, u)| u == at_kill[0].1),
        "{at_kill:?}"
    );

    let mut resumed = train_population(&dir, &folders);
    let line = resumed
        .wait_for_line("run finished:", RUN_LIMIT)
        .expect("the resumed population did not finish");
    assert!(resumed
        .wait_exit(Duration::from_secs(30))
        .expect("learner exits")
        .success());
    let fields = finished_fields(&line);
    assert_eq!(fields["agents"], 3, "{line}");
    assert!(fields["env_steps"] >= 3 * 1200, "{line}");
    assert!(fields["updates"] > at_kill[0].1, "{line}");

    let mut final_states = Vec::new();
    for folder in &folders {
        // Every agent evaluated its own policy at each snapshot, on the one case of the grid,
        // and has the reference controller's rows (evaluated once for all of them).
        let rounds = policy_rounds(folder);
        let nominal: Vec<u64> = rounds.keys().copied().collect();
        assert_eq!(nominal.len(), 4, "{}: {rounds:?}", folder.display());
        for (step, due) in nominal.iter().zip([0, 150, 600, 1200]) {
            assert!(
                *step >= due && *step < due + 150,
                "snapshot {step} due at {due}"
            );
        }
        let greedy = csv_rows(&folder.join("eval.csv"))
            .into_iter()
            .filter(|r| r[1] == "greedy")
            .count();
        assert_eq!(greedy, 1, "{}", folder.display());
        assert!(csv_rows(&folder.join("metrics.csv")).len() > 3);
        assert!(folder.join("learning_curve.png").is_file());
        final_states.push(checkpoint_state(folder).unwrap());
    }
    // Lockstep: one update count for all; each agent its own steps, all past the end.
    assert!(final_states
        .iter()
        .all(|&(s, u)| s >= 1200 && u == final_states[0].1));
    // Each agent its own demonstrations and pretraining; the one without demonstrations none.
    assert!(folders[0].join("demos/demos.bin").is_file());
    assert!(folders[2].join("demos/demos.bin").is_file());
    assert!(!folders[1].join("demos/demos.bin").exists());
    assert!(!folders[1].join("pretrain_policy.csv").exists());
    assert!(folders[0].join("pretrain_policy.csv").is_file());
    // Each agent learnt its own policy: their exported networks differ.
    let learner = workspace_binary("learner");
    let learner = learner.to_str().unwrap();
    let mut exported = Vec::new();
    for (index, folder) in folders.iter().enumerate() {
        let out = dir.join(format!("policy-{index}.safetensors"));
        let args = [
            "export-policy",
            folder.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        let output = run_bounded(learner, &args, &[], Duration::from_secs(60));
        assert!(output.status.success(), "{output:?}");
        exported.push(std::fs::read(&out).unwrap());
    }
    assert_ne!(exported[0], exported[1]);
    assert_ne!(exported[1], exported[2]);
}

#[test]
fn runs_that_differ_in_a_setting_are_refused_with_the_table_named() {
    let dir = scratch_dir("population-refused");
    let folders = [
        run_folder(&dir, "pop-a", 1, 0, ""),
        run_folder(
            &dir,
            "pop-b",
            2,
            0,
            "\n[finetune]\ncritic_warmup_updates = 10\n",
        ),
    ];
    let learner = workspace_binary("learner");
    let mut args = vec!["train", "--listen", "127.0.0.1:0", "--population"];
    args.extend(folders.iter().map(|f| f.to_str().unwrap()));
    let output = run_bounded(
        learner.to_str().unwrap(),
        &args,
        &[],
        Duration::from_secs(60),
    );
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("`pop-a` and `pop-b` cannot train as one population")
            && stderr.contains("`[finetune]`"),
        "{stderr}"
    );
}
