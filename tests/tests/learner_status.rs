//! The real learner binary serves `Status` on loopback and stops cleanly on SIGTERM.

use std::time::Duration;

use common::proto::{learner_client::LearnerClient, Phase, StatusRequest};
use integration_tests::LearnerProcess;

#[tokio::test]
async fn learner_answers_status_and_exits_cleanly_on_sigterm() {
    let learner = LearnerProcess::start();
    assert!(learner.addr.ip().is_loopback());
    let mut client = LearnerClient::connect(learner.endpoint())
        .await
        .expect("connect to learner");
    let status = client
        .status(StatusRequest::default())
        .await
        .expect("Status RPC")
        .into_inner();
    assert_eq!(status.version, env!("CARGO_PKG_VERSION"));
    assert_eq!(status.phase, Phase::Idle as i32);
    assert_eq!(status.transitions_received, 0);
    assert!(status.uptime_s >= 0.0 && status.uptime_s < 60.0);
    drop(client);

    let exit = learner
        .terminate(Duration::from_secs(5))
        .expect("learner did not exit within 5 s of SIGTERM");
    assert!(exit.success(), "learner exited with {exit}");
}
