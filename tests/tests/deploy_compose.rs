//! The workstation deployment with real containers: `deploy/build-images.sh` builds the images,
//! `deploy/compose.yaml` runs a learner and actors with TLS and a token, and the run survives what
//! containers go through. Every count is exact: committed transitions = demonstration steps +
//! online steps, so nothing is lost or counted twice.
//!
//! * the quick config (`docker compose up`, no other step) finishes with 3 actor containers, and
//!   its run folder outlives `docker compose down`;
//! * `docker kill` of one actor mid-episode and `docker network disconnect` of another for longer
//!   than the lease, in a run that only ends when the test stops it: the killed actor's episode is
//!   re-issued, the disconnected actor is forgotten and registers again, and the stop checkpoint's
//!   counts are exact;
//! * `docker compose restart learner` mid-run: the learner writes a stop checkpoint and the
//!   restarted container resumes from it (`--resume-existing`) to the end.
//!
//! Skipped, loudly, where no Docker Engine answers. Each project has its own name and is taken down
//! with its volumes when the test ends, pass or fail.

use std::collections::HashMap;
use std::path::Path;
use std::time::Duration;

use common::demos::DemoSet;
use integration_tests::docker::{
    self, copy_out, engine_or_skip, exclusive, logs, wait_exited, wait_for_log, ComposeProject,
};
use integration_tests::metrics::{free_port, scrape};
use integration_tests::python::repo_root;
use integration_tests::{finished_fields, scratch_dir};

/// A compose override that runs `compose.toml` from `configs` (mounted read-only) instead of the
/// quick config.
fn test_config_override(dir: &Path, configs: &Path) -> std::path::PathBuf {
    let text = format!(
        "services:\n  learner:\n    command:\n      - train\n      - --config=/config/compose.toml\n      \
         - --listen=0.0.0.0:50051\n      - --runs-dir=/runs\n      - --metrics-listen=0.0.0.0:9100\n      \
         - --tls-cert=/run/secrets/learner.pem\n      - --tls-key=/run/secrets/learner.key\n      \
         - --resume-existing\n      - --threads=1\n    volumes:\n      - {}:/config:ro\n",
        configs.display()
    );
    let path = dir.join("override.yaml");
    std::fs::write(&path, text).expect("write the compose override");
    path
}

/// `tests/configs/`, where the runs of these tests are configured.
fn test_configs() -> std::path::PathBuf {
    repo_root().join("tests/configs")
}

/// A copy of `tests/configs/compose.toml` in `dir/config/` whose budget no machine finishes while
/// a test is still injecting faults; the test ends such a run by stopping the learner.
fn open_ended_configs(dir: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(test_configs().join("compose.toml")).expect("compose.toml");
    let budget = "total_env_steps = 8000";
    assert!(text.contains(budget), "compose.toml sets `{budget}`");
    let configs = dir.join("config");
    std::fs::create_dir_all(&configs).expect("config folder");
    std::fs::write(
        configs.join("compose.toml"),
        text.replace(budget, "total_env_steps = 10000000"),
    )
    .expect("write the open-ended config");
    configs
}

/// The learner's `windfarm_tasks_reissued_total` counter, read from its published metrics.
fn reissued(metrics_port: u16) -> f64 {
    let metrics = scrape(format!("127.0.0.1:{metrics_port}").parse().unwrap())
        .expect("the learner's metrics are published on the host");
    metrics["windfarm_tasks_reissued_total"]
}

/// Kills `actor` (SIGKILL, no goodbye) until the learner re-issues a task it held: an actor that
/// the rate limiter holds back between episodes holds none, so a kill at such a moment loses
/// nothing and re-issues nothing; the container is started again and killed anew. Returns how
/// many kills it took.
fn kill_until_a_task_is_reissued(actor: &str, metrics_port: u16, lease: Duration) -> usize {
    for kill in 1..=20 {
        let before = reissued(metrics_port);
        docker::stdout_of(&docker::docker(&["kill", actor]), "docker kill");
        let deadline = std::time::Instant::now() + lease + Duration::from_secs(3);
        while std::time::Instant::now() < deadline {
            if reissued(metrics_port) > before {
                return kill;
            }
            std::thread::sleep(Duration::from_millis(250));
        }
        docker::stdout_of(&docker::docker(&["start", actor]), "docker start");
        std::thread::sleep(Duration::from_millis(1500 + 250 * kill as u64));
    }
    panic!("20 kills of {actor} and none re-issued a task");
}

/// The `key=value` fields of the learner's line starting with `prefix` (`run finished:`, `run
/// stopped:`).
fn learner_line(container: &str, prefix: &str) -> HashMap<String, u64> {
    let text = logs(container);
    let line = text
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no `{prefix}` line in the learner's log:\n{text}"));
    finished_fields(&line.replacen(prefix, "run finished:", 1))
}

/// Steps of the demonstration set the run in `/runs/<run>` wrote.
fn demo_steps(learner: &str, run: &str, scratch: &Path) -> u64 {
    copy_out(learner, &format!("/runs/{run}/demos/demos.bin"), scratch);
    let demos = DemoSet::read(&scratch.join("demos.bin")).expect("demonstrations");
    demos.steps() as u64
}

/// How often the learner logged a registration of an actor whose name starts with `host`.
fn registrations(learner: &str, host: &str) -> usize {
    logs(learner)
        .lines()
        .filter(|l| l.contains("actor registered") && l.contains(&format!("name={host}")))
        .count()
}

#[test]
fn compose_up_runs_the_quick_config_with_three_actors() {
    if !engine_or_skip("compose_up_runs_the_quick_config_with_three_actors") {
        return;
    }
    let _one_at_a_time = exclusive();
    docker::images();
    let scratch = scratch_dir("compose-quick");
    let project = ComposeProject::new("quick", &[], &scratch.join("secrets"), free_port());
    project.up(3);
    let learner = project.learner();
    let actors = project.containers("actor");
    assert_eq!(actors.len(), 3, "three actor containers");
    let code = wait_exited(&learner, Duration::from_secs(420));
    assert_eq!(
        code,
        Some(0),
        "the learner finishes the quick run:\n{}",
        logs(&learner)
    );
    for actor in &actors {
        assert_eq!(
            wait_exited(actor, Duration::from_secs(60)),
            Some(0),
            "actor {actor} leaves when the run is over:\n{}",
            logs(actor)
        );
        assert!(
            registrations(&learner, &actor[..12]) >= 1,
            "actor {actor} registered (its host name is its id)"
        );
    }
    let fields = learner_line(&learner, "run finished:");
    assert!(
        fields["env_steps"] >= 2000,
        "the quick run's budget: {fields:?}"
    );
    assert_eq!(
        fields["transitions"],
        demo_steps(&learner, "quick", &scratch) + fields["env_steps"],
        "transitions = demonstration steps + online steps"
    );
    copy_out(&learner, "/runs/quick/eval.csv", &scratch);
    copy_out(&learner, "/runs/quick/checkpoints/latest", &scratch);
    // `down` without -v keeps the run folder's volume (the Drop guard removes it).
    let down = project.compose(&["down", "-t", "5"], Duration::from_secs(120));
    docker::stdout_of(&down, "compose down");
    let volume = format!("{}_runs", project.name);
    docker::stdout_of(
        &docker::docker(&["volume", "inspect", &volume]),
        "the runs volume after down",
    );
}

#[test]
fn killed_and_disconnected_actors_lose_nothing_and_add_nothing() {
    if !engine_or_skip("killed_and_disconnected_actors_lose_nothing_and_add_nothing") {
        return;
    }
    let _one_at_a_time = exclusive();
    docker::images();
    let scratch = scratch_dir("compose-faults");
    let port = free_port();
    // The run only ends when the test stops the learner, so every fault lands mid-run however fast
    // the machine is.
    let configs = open_ended_configs(&scratch);
    let project = ComposeProject::new(
        "faults",
        &[&test_config_override(&scratch, &configs)],
        &scratch.join("secrets"),
        port,
    );
    project.up(3);
    let learner = project.learner();
    let actors = project.containers("actor");
    assert!(
        wait_for_log(&learner, "pretraining done", Duration::from_secs(240)).is_some(),
        "the run reaches online training:\n{}",
        logs(&learner)
    );
    std::thread::sleep(Duration::from_secs(2));
    let metrics = scrape(format!("127.0.0.1:{port}").parse().unwrap())
        .expect("the learner's metrics are published on the host");
    // At least the three containers: on a saturated machine an actor whose first Register timed
    // out registers again, and its abandoned id counts until its lease runs out.
    assert!(metrics["windfarm_actors_connected"] >= 3.0, "{metrics:?}");
    // A crash mid-episode: its lease (3 s) runs out and the episode is re-issued.
    let lease = Duration::from_secs(3);
    let kills = kill_until_a_task_is_reissued(&actors[0], port, lease);
    // A network cut longer than the lease: the learner forgets the actor (re-issuing its task, if
    // it held one); back on the network, the actor registers again.
    let network = project.network();
    docker::stdout_of(
        &docker::docker(&["network", "disconnect", &network, &actors[1]]),
        "docker network disconnect",
    );
    std::thread::sleep(lease + Duration::from_secs(5));
    docker::stdout_of(
        &docker::docker(&["network", "connect", &network, &actors[1]]),
        "docker network connect",
    );
    let actor_log = logs(&actors[1]);
    let first_id = actor_log
        .lines()
        .find_map(|l| l.split("registered actor_id=").nth(1))
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("the disconnected actor's first id:\n{actor_log}"))
        .to_string();
    assert!(
        logs(&learner).contains(&format!("forgotten actor={first_id}")),
        "the learner forgot actor {first_id} after its lease:\n{}",
        logs(&learner)
    );
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    while registrations(&learner, &actors[1][..12]) < 2 && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(500));
    }
    assert!(
        registrations(&learner, &actors[1][..12]) >= 2,
        "the disconnected actor registered again:\n{}",
        logs(&actors[1])
    );
    // Let the reconnected actor work a little, then end the run with a stop checkpoint.
    std::thread::sleep(Duration::from_secs(2));
    let stop = project.compose(&["stop", "-t", "30", "learner"], Duration::from_secs(120));
    docker::stdout_of(&stop, "compose stop learner");
    assert_eq!(
        wait_exited(&learner, Duration::from_secs(60)),
        Some(0),
        "the learner stops cleanly:\n{}",
        logs(&learner)
    );
    let fields = learner_line(&learner, "run stopped:");
    assert!(fields["env_steps"] > 0, "{fields:?}");
    assert!(
        fields["tasks_reissued"] >= 1,
        "the killed actor's episode was re-issued ({kills} kills): {fields:?}"
    );
    assert_eq!(
        fields["transitions"],
        demo_steps(&learner, "compose", &scratch) + fields["env_steps"],
        "transitions = demonstration steps + online steps: nothing lost, nothing twice"
    );
}

#[test]
fn a_restarted_learner_container_resumes_from_its_checkpoint() {
    if !engine_or_skip("a_restarted_learner_container_resumes_from_its_checkpoint") {
        return;
    }
    let _one_at_a_time = exclusive();
    docker::images();
    let scratch = scratch_dir("compose-restart");
    let project = ComposeProject::new(
        "restart",
        &[&test_config_override(&scratch, &test_configs())],
        &scratch.join("secrets"),
        free_port(),
    );
    project.up(2);
    let learner = project.learner();
    assert!(
        wait_for_log(&learner, "pretraining done", Duration::from_secs(240)).is_some(),
        "the run reaches online training:\n{}",
        logs(&learner)
    );
    std::thread::sleep(Duration::from_secs(4));
    let restart = project.compose(
        &["restart", "-t", "30", "learner"],
        Duration::from_secs(120),
    );
    docker::stdout_of(&restart, "compose restart learner");
    assert_eq!(
        wait_exited(&learner, Duration::from_secs(300)),
        Some(0),
        "the resumed run finishes:\n{}",
        logs(&learner)
    );
    let stopped = learner_line(&learner, "run stopped:");
    let finished = learner_line(&learner, "run finished:");
    assert!(
        logs(&learner).contains("the run exists: resuming it"),
        "the restarted learner resumed:\n{}",
        logs(&learner)
    );
    assert!(
        stopped["env_steps"] > 0,
        "stopped mid-training: {stopped:?}"
    );
    assert!(finished["env_steps"] >= 8000, "{finished:?}");
    // The resumed process committed only online steps, from the stop checkpoint on.
    assert_eq!(
        finished["transitions"],
        finished["env_steps"] - stopped["env_steps"],
        "stopped {stopped:?}, finished {finished:?}"
    );
}
