//! The optional bearer token: a learner started with `WINDFARM_TOKEN` refuses calls without it and
//! serves actors that carry it.

use std::time::Duration;

use common::auth::{BearerToken, TOKEN_ENV};
use common::proto::learner_client::LearnerClient;
use common::proto::StatusRequest;
use integration_tests::{eventually, ActorProcess, LearnerProcess};
use tonic::transport::Endpoint;

#[tokio::test]
async fn a_learner_with_a_token_serves_only_callers_that_carry_it() {
    let token = "t0ken-for-tests";
    let learner = LearnerProcess::start_with_env(
        &["serve", "--listen", "127.0.0.1:0"],
        None,
        &[(TOKEN_ENV, token)],
    );
    let mut anonymous = LearnerClient::connect(learner.endpoint()).await.unwrap();
    let refused = anonymous
        .status(StatusRequest::default())
        .await
        .unwrap_err();
    assert_eq!(refused.code(), tonic::Code::Unauthenticated);
    assert!(
        refused.message().contains(TOKEN_ENV),
        "{}",
        refused.message()
    );

    let channel = Endpoint::from_shared(learner.endpoint())
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut authed =
        LearnerClient::with_interceptor(channel, BearerToken::new(Some(token)).unwrap());
    authed
        .status(StatusRequest::default())
        .await
        .expect("the token is accepted");

    let mut stranger =
        ActorProcess::start_with_env(&learner.endpoint(), "stranger", &[(TOKEN_ENV, "")]);
    let status = stranger
        .wait_exit(Duration::from_secs(10))
        .expect("an actor without the token is refused and exits");
    assert_eq!(
        status.code(),
        Some(2),
        "refusal is a one-line error, exit 2"
    );

    let _member =
        ActorProcess::start_with_env(&learner.endpoint(), "member", &[(TOKEN_ENV, token)]);
    eventually(
        Duration::from_secs(15),
        "the actor with the token never registered",
        || {
            let mut client = authed.clone();
            async move {
                let status = client.status(StatusRequest::default()).await.unwrap();
                status.into_inner().actors_registered == 1
            }
        },
    )
    .await;
}
