//! The actor process on its own: it waits for a learner that is not up yet (reconnecting with
//! backoff), registers once it is, and stops cleanly on SIGTERM; and a local actor exits when the
//! learner that started it is killed.

use std::net::TcpListener;
use std::time::Duration;

use common::proto::learner_client::LearnerClient;
use common::proto::StatusRequest;
use integration_tests::{
    eventually, scratch_dir, test_config, ActorProcess, LearnerProcess, Signal,
};

fn free_loopback_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port()
}

#[tokio::test]
async fn an_actor_started_before_its_learner_registers_once_it_is_up_and_stops_on_sigterm() {
    let port = free_loopback_port();
    let endpoint = format!("http://127.0.0.1:{port}");
    let mut actor = ActorProcess::start(&endpoint, "early-bird");
    // The learner is unreachable for a while; the actor must keep trying.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    assert!(
        actor.wait_exit(Duration::ZERO).is_none(),
        "the actor gave up"
    );
    let listen = format!("127.0.0.1:{port}");
    let learner = LearnerProcess::start_with(&["serve", "--listen", &listen], None);
    let client = LearnerClient::connect(learner.endpoint()).await.unwrap();
    eventually(
        Duration::from_secs(15),
        "the actor never registered",
        || {
            let mut client = client.clone();
            async move {
                let status = client.status(StatusRequest::default()).await.unwrap();
                status.into_inner().actors_registered == 1
            }
        },
    )
    .await;
    actor.terminate();
    let status = actor
        .wait_exit(Duration::from_secs(5))
        .expect("the actor did not stop within 5 s of SIGTERM");
    assert!(status.success(), "actor exited with {status}");
}

/// Live (not zombie) processes whose command line holds `needle`.
fn live_processes_with(needle: &str) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| {
            let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
            let zombie = stat.rsplit(") ").next().is_some_and(|s| s.starts_with('Z'));
            !zombie && String::from_utf8_lossy(&cmdline).contains(needle)
        })
        .collect()
}

#[tokio::test]
async fn local_actors_exit_when_their_learner_is_killed() {
    let dir = scratch_dir("orphans");
    let config = test_config("tiny-deterministic");
    let mut learner = LearnerProcess::train(&config, &dir, &["--local-actors", "2"]);
    // The local actors are the processes that name the learner's address.
    let address = format!("http://{}", learner.addr);
    eventually(
        Duration::from_secs(30),
        "the local actors never started",
        || {
            let found = live_processes_with(&address).len();
            async move { found == 2 }
        },
    )
    .await;
    // What an OOM kill or a node failure does: no chance to stop the children.
    learner.signal(Signal::Kill);
    learner.wait_exit(Duration::from_secs(5));
    eventually(
        Duration::from_secs(10),
        "local actors outlived their learner by 10 s",
        || {
            let left = live_processes_with(&address);
            async move { left.is_empty() }
        },
    )
    .await;
}
