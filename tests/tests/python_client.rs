//! The external-simulator example (`examples/python/windfarm_client.py`, a user of
//! `windfarm_gym.ExternalSimulator`) against a real learner on `tests/configs/external.toml`
//! (1 s leases): two toy-farm clients feed a whole run through `Act` or a local numpy copy of the
//! broadcast policy; the fast one leaves after half of it, the slow one starts with a reset that
//! outlasts the lease (the learner checks leases while other clients call and while it waits for
//! episodes in flight at a snapshot).
//!
//! * With heartbeats (the default), the slow reset loses nothing: no task is re-issued.
//! * With its heartbeats off, the learner forgets the slow client mid-episode; the client
//!   registers again under a new id and goes on, and the run still finishes.
//!
//! Needs grpcio, grpcio-tools, numpy and gymnasium in the repository's `.venv` (`scripts/test.sh`).

use std::time::Duration;

use integration_tests::python::{installed_package, repo_root, PythonExit, PythonProcess};
use integration_tests::{csv_rows, finished_fields, scratch_dir, test_config, LearnerProcess};

const RUN_LIMIT: Duration = Duration::from_secs(180);
/// The step budget of tests/configs/external.toml.
const BUDGET_STEPS: u64 = 200;
/// Episodes the fast client runs before it leaves (half of the budget's 10).
const FAST_EPISODES: &str = "5";
/// The slow client's first reset: 4 leases, so that its lease expires even when a saturated
/// machine delays the learner's lease check by a few seconds.
const SLOW_RESET_S: &str = "4.0";

/// The example client against `learner_addr` with extra flags.
fn start_client(learner_addr: &str, flags: &[&str]) -> PythonProcess {
    let example = repo_root().join("examples/python/windfarm_client.py");
    let example = example.to_str().expect("UTF-8 path");
    let site = installed_package().display().to_string();
    let args = [&[example, "--learner", learner_addr], flags].concat();
    PythonProcess::start(&args, &repo_root(), &[("PYTHONPATH", site.as_str())])
}

/// Runs the learner on the external config with a fast client and a slow one (`slow_flags`);
/// returns the "run finished" fields and both clients' exits.
fn run_with_two_clients(
    test: &str,
    slow_flags: &[&str],
) -> (
    std::collections::HashMap<String, u64>,
    PythonExit,
    PythonExit,
) {
    let dir = scratch_dir(test);
    let config = test_config("external");
    let mut learner = LearnerProcess::train(&config, &dir, &[]);
    let addr = learner.addr.to_string();
    let slow = start_client(
        &addr,
        &[&["--first-reset-delay-s", SLOW_RESET_S], slow_flags].concat(),
    );
    // The fast client leaves after half the budget, so the run cannot end while the slow one is
    // still in its first reset: the rest is the slow client's.
    let fast = start_client(&addr, &["--max-episodes", FAST_EPISODES]);
    let Some(line) = learner.wait_for_line("run finished:", RUN_LIMIT) else {
        // Waiting briefly on a client that is still running panics with its output.
        let exit = slow.wait(Duration::from_secs(5));
        panic!(
            "the run fed by the Python clients did not finish; the slow client left: {}\n{}",
            exit.status, exit.stderr
        );
    };
    let fast = fast.wait(Duration::from_secs(30));
    let slow = slow.wait(Duration::from_secs(30));
    for (name, exit) in [("fast", &fast), ("slow", &slow)] {
        assert!(
            exit.status.success(),
            "the {name} client failed: {}\n{}",
            exit.status,
            exit.stderr
        );
    }
    assert!(learner
        .wait_exit(Duration::from_secs(30))
        .expect("learner exits")
        .success());
    let run = dir.join("runs").join("external");
    let metrics = csv_rows(&run.join("metrics.csv"));
    assert!(!metrics.is_empty(), "metrics.csv has no rows");
    let latest = std::fs::read_to_string(run.join("checkpoints").join("latest"))
        .expect("a checkpoint marker");
    assert!(
        run.join("checkpoints")
            .join(latest.trim())
            .join("run_state.toml")
            .is_file(),
        "no checkpoint"
    );
    (finished_fields(&line), fast, slow)
}

#[test]
fn heartbeats_keep_a_slow_reset_alive_while_two_python_clients_feed_a_run_through_act() {
    let (fields, _fast, slow) = run_with_two_clients("python-client-heartbeats", &[]);
    assert!(fields["env_steps"] >= BUDGET_STEPS, "{fields:?}");
    // No demonstrations: every committed transition is one of the clients' online steps.
    assert_eq!(fields["transitions"], fields["env_steps"], "{fields:?}");
    assert!(
        fields["updates"] > 0,
        "the learner never trained: {fields:?}"
    );
    assert_eq!(fields["batches_rejected"], 0, "{fields:?}");
    assert_eq!(
        fields["tasks_reissued"], 0,
        "the slow reset lost its lease despite the heartbeats: {fields:?}\n{}",
        slow.stderr
    );
    assert_eq!(
        slow.stderr.matches("registered as actor").count(),
        1,
        "{}",
        slow.stderr
    );
}

#[test]
fn without_heartbeats_a_forgotten_client_registers_again_and_the_run_finishes() {
    let (fields, _fast, slow) = run_with_two_clients(
        "python-client-forgotten",
        &["--no-heartbeats", "--local-policy"],
    );
    assert!(fields["env_steps"] >= BUDGET_STEPS, "{fields:?}");
    assert_eq!(fields["transitions"], fields["env_steps"], "{fields:?}");
    assert!(
        fields["tasks_reissued"] >= 1,
        "the slow client's task should have expired: {fields:?}\n{}",
        slow.stderr
    );
    assert!(slow.stderr.contains("registering again"), "{}", slow.stderr);
    assert!(
        slow.stderr.matches("registered as actor").count() >= 2,
        "{}",
        slow.stderr
    );
}
