//! The external-simulator example (`examples/python/windfarm_client.py`) against a real learner:
//! the Python client generates its stubs from `proto/`, registers, steps its toy farm with actions
//! from `Act`, streams every transition, has one NaN batch refused, and leaves on `Shutdown`.
//!
//! Needs grpcio and grpcio-tools in the repository's `.venv` (`scripts/test.sh` installs them).

use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use integration_tests::{csv_rows, finished_fields, scratch_dir, test_config, LearnerProcess};

const PYTHON: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../.venv/bin/python");
const CLIENT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../examples/python/windfarm_client.py"
);
const RUN_LIMIT: Duration = Duration::from_secs(120);
/// The step budget of tests/configs/external.toml.
const BUDGET_STEPS: u64 = 200;

/// The Python client's process, killed if the test fails before it exits.
struct ClientProcess(Child);

impl ClientProcess {
    fn start(learner_addr: &str) -> Self {
        assert!(
            Path::new(PYTHON).exists(),
            "{PYTHON} is missing; run scripts/test.sh (it sets up .venv with grpcio)"
        );
        let child = Command::new(PYTHON)
            .args([CLIENT, "--learner", learner_addr, "--send-malformed-batch"])
            .stdin(Stdio::null())
            .stdout(Stdio::inherit())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn the Python client");
        Self(child)
    }

    fn wait_exit(&mut self, limit: Duration) -> Option<ExitStatus> {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            if let Some(status) = self.0.try_wait().expect("wait for the client") {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }
}

impl Drop for ClientProcess {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_python_example_client_feeds_a_whole_run_through_act_and_push_transitions() {
    let dir = scratch_dir("python-client");
    let config = test_config("external");
    let mut learner = LearnerProcess::start_with(
        &[
            "train",
            "--config",
            config.to_str().unwrap(),
            "--listen",
            "127.0.0.1:0",
        ],
        Some(&dir),
    );
    let mut client = ClientProcess::start(&learner.addr.to_string());

    let line = learner
        .wait_for_line("run finished:", RUN_LIMIT)
        .expect("the run fed by the Python client did not finish");
    let fields = finished_fields(&line);
    assert!(fields["env_steps"] >= BUDGET_STEPS, "{fields:?}");
    // No demonstrations: every committed transition is one of the client's online steps.
    assert_eq!(fields["transitions"], fields["env_steps"], "{fields:?}");
    assert!(
        fields["updates"] > 0,
        "the learner never trained: {fields:?}"
    );
    assert_eq!(
        fields["batches_rejected"], 1,
        "exactly the client's NaN batch is refused: {fields:?}"
    );
    assert_eq!(fields["tasks_reissued"], 0, "{fields:?}");

    let status = client
        .wait_exit(Duration::from_secs(30))
        .expect("the client did not leave after the run");
    assert!(status.success(), "the Python client failed: {status}");
    assert!(learner
        .wait_exit(Duration::from_secs(30))
        .expect("learner exits")
        .success());

    let run = dir.join("runs").join("external");
    let metrics = csv_rows(&run.join("metrics.csv"));
    assert!(!metrics.is_empty(), "metrics.csv has no rows");
    let latest = std::fs::read_to_string(run.join("checkpoints").join("latest"))
        .expect("a checkpoint marker");
    let checkpoint = run.join("checkpoints").join(latest.trim());
    assert!(
        checkpoint.join("run_state.toml").is_file(),
        "no checkpoint in {}",
        checkpoint.display()
    );
}
