//! The gRPC service's weight side over a real loopback socket: weight broadcast (newest first,
//! every agent of a population) and remote inference (`Act`) with the published weights. Tasks,
//! leases and commits: `service.rs`.

mod service_harness;

use std::time::Duration;

use common::policy::{encode_weights, NamedTensor};
use common::proto::{ActRequest, StatusRequest, WatchWeightsRequest};
use service_harness::{register, start, start_population};
use tokio_stream::StreamExt;

fn tiny_policy_weights(obs: usize, act: usize) -> Vec<u8> {
    let hidden = 8;
    let tensor = |name: &str, shape: Vec<usize>, value: f32| NamedTensor {
        name: name.into(),
        data: vec![value; shape.iter().product()],
        shape,
    };
    encode_weights(&[
        tensor("hidden.0.weight", vec![hidden, obs], 0.01),
        tensor("hidden.0.bias", vec![hidden], 0.1),
        tensor("hidden.1.weight", vec![hidden, hidden], 0.02),
        tensor("hidden.1.bias", vec![hidden], 0.0),
        tensor("mean.weight", vec![act, hidden], 0.3),
        tensor("mean.bias", vec![act], 0.0),
        tensor("log_std.weight", vec![act, hidden], 0.0),
        tensor("log_std.bias", vec![act], -1.0),
        NamedTensor {
            name: "log_std_bounds".into(),
            shape: vec![2],
            data: vec![-20.0, 2.0],
        },
    ])
}

#[tokio::test]
async fn watchers_get_the_newest_weights_first_and_act_uses_them() {
    let mut h = start(Duration::from_secs(30)).await;
    let (actor, obs, act) = register(&mut h.client).await;
    let request = ActRequest {
        actor_id: actor,
        observation_dim: obs as u32,
        count: 2,
        observations: vec![0.5; 2 * obs],
        deterministic: true,
        agent: 0,
    };
    let status = h.client.act(request.clone()).await.unwrap_err();
    assert_eq!(status.code(), tonic::Code::FailedPrecondition);

    h.state.agents[0]
        .weights
        .publish(1, 10, tiny_policy_weights(obs, act));
    h.state.agents[0]
        .weights
        .publish(2, 20, tiny_policy_weights(obs, act));
    let mut stream = h
        .client
        .watch_weights(WatchWeightsRequest { actor_id: actor })
        .await
        .unwrap()
        .into_inner();
    let first = stream.next().await.unwrap().unwrap();
    assert_eq!(first.version, 2, "newest version first");
    h.state.agents[0]
        .weights
        .publish(3, 30, tiny_policy_weights(obs, act));
    let next = stream.next().await.unwrap().unwrap();
    assert_eq!((next.version, next.learner_step), (3, 30));

    let reply = h.client.act(request).await.unwrap().into_inner();
    assert_eq!(reply.policy_version, 3);
    assert_eq!(reply.actions.len(), 2 * act);
    // hidden = relu(0.01·24·0.5 + 0.1) = 0.22 each; relu(0.02·8·0.22) = 0.0352; mean = 0.3·8·0.0352.
    let expected = (0.3f32 * 8.0 * 0.0352).tanh();
    for a in &reply.actions {
        assert!((a - expected).abs() < 1e-5, "{a} vs {expected}");
    }
}

#[tokio::test]
async fn a_population_streams_every_agents_weights_and_acts_with_the_one_asked_for() {
    let mut h = start_population(Duration::from_secs(30), 2).await;
    let (actor, obs, act) = register(&mut h.client).await;
    h.state.agents[0]
        .weights
        .publish(1, 10, tiny_policy_weights(obs, act));
    h.state.agents[1]
        .weights
        .publish(1, 10, tiny_policy_weights(obs, act));
    assert_eq!(h.state.policy_version(), 1);
    let mut stream = h
        .client
        .watch_weights(WatchWeightsRequest { actor_id: actor })
        .await
        .unwrap()
        .into_inner();
    let mut seen = Vec::new();
    for _ in 0..2 {
        let w = stream.next().await.unwrap().unwrap();
        assert_eq!(w.agents, 2);
        seen.push((w.agent, w.version));
    }
    seen.sort();
    assert_eq!(seen, vec![(0, 1), (1, 1)], "every agent's newest at once");
    h.state.agents[1]
        .weights
        .publish(2, 20, tiny_policy_weights(obs, act));
    let next = stream.next().await.unwrap().unwrap();
    assert_eq!((next.agent, next.version), (1, 2));
    assert_eq!(h.state.policy_version(), 1, "the lowest agent's newest");

    let request = ActRequest {
        actor_id: actor,
        observation_dim: obs as u32,
        count: 1,
        observations: vec![0.5; obs],
        deterministic: true,
        agent: 1,
    };
    let reply = h.client.act(request.clone()).await.unwrap().into_inner();
    assert_eq!(reply.policy_version, 2, "agent 1's newest");
    let status = h
        .client
        .act(ActRequest {
            agent: 2,
            ..request
        })
        .await
        .unwrap_err();
    assert_eq!(status.code(), tonic::Code::InvalidArgument);
    assert!(
        status.message().contains("agent 2 does not exist"),
        "{}",
        status.message()
    );
    let reply = h
        .client
        .status(StatusRequest { actor_id: 0 })
        .await
        .unwrap()
        .into_inner();
    assert_eq!((reply.agents, reply.policy_version), (2, 1));
}
