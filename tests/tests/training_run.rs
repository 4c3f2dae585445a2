//! Whole training runs with real processes on loopback: the learner, `actor work` processes, a
//! killed actor, a rogue client with malformed batches, and a killed-and-resumed learner.

use std::time::Duration;

use common::demos::DemoSet;
use common::proto::learner_client::LearnerClient;
use common::proto::{Capabilities, RegisterRequest};
use integration_tests::rogue::{rogue_batch, vanish_mid_episode};
use integration_tests::{
    checkpoint_state, csv_rows, finished_fields, scratch_dir, test_config, ActorProcess,
    LearnerProcess,
};

const RUN_LIMIT: Duration = Duration::from_secs(240);

/// A client that registers and pushes three malformed batches; returns the status codes.
async fn rogue_pushes(endpoint: String) -> Vec<tonic::Code> {
    let mut client = LearnerClient::connect(endpoint)
        .await
        .expect("rogue connects");
    let reply = client
        .register(RegisterRequest {
            actor_name: "rogue".into(),
            protocol_version: 1,
            capabilities: Some(Capabilities {
                environments: 1,
                ..Default::default()
            }),
        })
        .await
        .expect("rogue registers")
        .into_inner();
    let id = reply.actor_id;
    let mut nan = rogue_batch(id, 1, 24);
    nan.rewards[0] = f32::NAN;
    let mut codes = Vec::new();
    for batch in [rogue_batch(id, 1, 23), nan, rogue_batch(id, 999_999, 24)] {
        let status = client
            .push_transitions(tokio_stream::iter(vec![batch]))
            .await
            .expect_err("malformed batch must be refused");
        codes.push(status.code());
    }
    codes
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn three_actors_run_every_phase_despite_a_killed_actor_and_a_rogue_client() {
    let dir = scratch_dir("pipeline");
    let config = test_config("tiny");
    let config = config.to_str().unwrap();
    let learner = LearnerProcess::start_with(
        &["train", "--config", config, "--listen", "127.0.0.1:0"],
        Some(&dir),
    );
    let endpoint = learner.endpoint();
    // First an actor that dies mid-episode: its task must be re-issued, its transitions dropped.
    let expert_only = Capabilities {
        environments: 1,
        can_collect_expert: true,
        ..Default::default()
    };
    vanish_mid_episode(endpoint.clone(), expert_only, 0).await;
    let mut actors: Vec<ActorProcess> = (0..3)
        .map(|i| ActorProcess::start(&endpoint, &format!("test-actor-{i}")))
        .collect();
    // Crash one of the real actors too, wherever it is.
    tokio::time::sleep(Duration::from_millis(300)).await;
    actors[1].kill();
    let codes = rogue_pushes(endpoint).await;
    assert_eq!(
        codes,
        vec![
            tonic::Code::InvalidArgument,
            tonic::Code::InvalidArgument,
            tonic::Code::FailedPrecondition
        ]
    );

    let (line, mut learner) = learner
        .wait_for_line_async("run finished:", RUN_LIMIT)
        .await;
    let fields = finished_fields(&line.expect("the run did not finish"));
    assert!(fields["env_steps"] >= 150, "{fields:?}");
    assert_eq!(fields["batches_rejected"], 3, "{fields:?}");
    assert!(
        fields["tasks_reissued"] >= 1,
        "the killed actor's task was not re-issued: {fields:?}"
    );

    let run = dir.join("runs").join("tiny");
    let demos = DemoSet::read(&run.join("demos").join("demos.bin")).expect("demonstrations");
    assert_eq!(
        demos.episodes.len(),
        3,
        "exactly the configured demonstrations"
    );
    // Nothing lost or counted twice: committed transitions are the demonstrations plus the
    // online steps, exactly.
    assert_eq!(
        fields["transitions"],
        demos.steps() as u64 + fields["env_steps"]
    );

    for artefact in [
        "config.toml",
        "pretrain_policy.csv",
        "pretrain_critic.csv",
        "learning_curve.png",
    ] {
        assert!(run.join(artefact).is_file(), "missing {artefact}");
    }
    assert!(csv_rows(&run.join("metrics.csv")).len() >= 2);
    let eval = csv_rows(&run.join("eval.csv"));
    let initial: Vec<_> = eval.iter().filter(|r| r[0] == "0").collect();
    assert_eq!(
        initial.len(),
        2,
        "initial round: the policy and the greedy reference"
    );
    let mut snapshots: Vec<u64> = eval
        .iter()
        .filter(|r| &r[0] != "0")
        .map(|r| {
            assert_eq!(&r[1], "policy");
            r[0].parse().unwrap()
        })
        .collect();
    let rows = snapshots.len();
    snapshots.dedup();
    assert_eq!(
        rows,
        snapshots.len(),
        "one evaluation row per snapshot and case"
    );
    assert_eq!(*snapshots.last().unwrap(), fields["env_steps"]);
    let checkpoints = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().is_dir())
        .count();
    assert_eq!(
        checkpoints,
        snapshots.len() + 1,
        "a checkpoint per snapshot, and one at step 0 after pretraining"
    );

    assert!(learner
        .wait_exit(Duration::from_secs(30))
        .expect("learner exits")
        .success());
    for (i, actor) in actors.iter_mut().enumerate().filter(|(i, _)| *i != 1) {
        let status = actor
            .wait_exit(Duration::from_secs(15))
            .unwrap_or_else(|| panic!("actor {i} did not leave after the run"));
        assert!(status.success(), "actor {i}: {status}");
    }
}

#[test]
fn a_killed_learner_resumes_from_its_checkpoint_with_its_step_count() {
    let dir = scratch_dir("resume");
    // The tiny run, ten times longer, so that the learner can be killed between snapshots, with
    // listed snapshot steps and the "safe" fine-tuning preset (scaled down), whose demonstrations
    // the resumed run reads back from the run folder.
    let tiny = std::fs::read_to_string(test_config("tiny")).unwrap();
    let config = dir.join("resume.toml");
    let longer = tiny
        .replace("total_env_steps = 150", "total_env_steps = 1500")
        .replace(
            "snapshot_interval_steps = 75",
            "snapshot_steps = [0, 100, 400]",
        );
    let finetune = "\n[finetune]\npreset = \"safe\"\ncritic_td_updates = 20\n\
                    critic_warmup_updates = 20\nbc_hold_updates = 200\nbc_decay_updates = 300\n";
    std::fs::write(&config, longer + finetune).unwrap();
    let mut first = LearnerProcess::train(&config, &dir, &["--local-actors", "1"]);
    let run = dir.join("runs").join("tiny");
    let deadline = std::time::Instant::now() + RUN_LIMIT;
    let (steps_at_kill, updates_at_kill) = loop {
        if let Some(state) = checkpoint_state(&run) {
            break state;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "no checkpoint appeared"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    first.kill_group();
    let demos_written = std::fs::metadata(run.join("demos").join("demos.bin"))
        .unwrap()
        .modified()
        .unwrap();

    let resume_dir = run.to_str().unwrap().to_string();
    let mut resumed = LearnerProcess::start_with(
        &[
            "train",
            "--resume",
            &resume_dir,
            "--listen",
            "127.0.0.1:0",
            "--local-actors",
            "1",
        ],
        Some(&dir),
    );
    let line = resumed
        .wait_for_line("run finished:", RUN_LIMIT)
        .expect("the resumed run did not finish");
    let fields = finished_fields(&line);
    assert!(fields["env_steps"] >= 1500, "{fields:?}");
    assert!(
        fields["env_steps"] > steps_at_kill,
        "the step count continued from {steps_at_kill}"
    );
    assert!(
        fields["updates"] > updates_at_kill,
        "updates continued from {updates_at_kill}: {fields:?}"
    );
    // The resumed run collected only online steps: no demonstrations again.
    assert_eq!(fields["transitions"], fields["env_steps"] - steps_at_kill);
    let demos_now = std::fs::metadata(run.join("demos").join("demos.bin"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(
        demos_written, demos_now,
        "demonstrations are not collected again"
    );
    assert!(resumed
        .wait_exit(Duration::from_secs(30))
        .expect("learner exits")
        .success());
    // Snapshots at the listed steps and the end, each at the first episode boundary after it.
    let eval = csv_rows(&run.join("eval.csv"));
    let mut steps: Vec<u64> = eval.iter().map(|r| r[0].parse().unwrap()).collect();
    steps.dedup();
    assert_eq!(steps.len(), 4, "snapshots {steps:?}");
    for (step, due) in steps.iter().zip([0, 100, 400, 1500]) {
        assert!(
            *step >= due && *step < due + 100,
            "snapshot {step} due at {due}"
        );
    }
    // The calibration set the target entropy from the pretrained policy, and it survived the
    // resume: every checkpoint's agent carries the same value.
    let target_entropy = |step: u64| -> f64 {
        let manifest = run
            .join("checkpoints")
            .join(format!("step_{step}"))
            .join("manifest.toml");
        let text = std::fs::read_to_string(&manifest).unwrap();
        let table: toml::Table = text.parse().unwrap();
        table["sac"]["target_entropy"]
            .as_float()
            .expect("a calibrated target entropy")
    };
    let first_value = target_entropy(0);
    assert!(
        first_value.is_finite() && first_value != -4.0,
        "{first_value}"
    );
    assert_eq!(target_entropy(*steps.last().unwrap()), first_value);
}
