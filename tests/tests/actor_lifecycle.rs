//! The actor process on its own: it waits for a learner that is not up yet (reconnecting with
//! backoff), registers once it is, and stops cleanly on SIGTERM.

use std::net::TcpListener;
use std::time::Duration;

use common::proto::learner_client::LearnerClient;
use common::proto::StatusRequest;
use integration_tests::{eventually, ActorProcess, LearnerProcess};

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
