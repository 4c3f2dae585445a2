//! Clients that misbehave on purpose: a batch to bend into malformed shapes, and an actor that
//! takes a task, sends part of its episode and vanishes, as a crashed actor does.

use std::time::Duration;

use common::proto::learner_client::LearnerClient;
use common::proto::{
    next_task_reply, Capabilities, NextTaskRequest, RegisterRequest, Task, TransitionBatch,
};

/// One well-formed transition of task `task_id` with `obs` observation values (24 for the 2×2
/// farm) and 4 actions, the last of its episode; tests bend it into malformed shapes.
pub fn rogue_batch(actor_id: u64, task_id: u64, obs: u32) -> TransitionBatch {
    TransitionBatch {
        actor_id,
        task_id,
        policy_version: 1,
        sequence: 0,
        observation_dim: obs,
        action_dim: 4,
        count: 1,
        observations: vec![0.0; obs as usize],
        actions: vec![0.0; 4],
        rewards: vec![0.0],
        next_observations: vec![0.0; obs as usize],
        truncated: vec![true],
        terminal: vec![false],
        agent: 0,
    }
}

/// A client with `capabilities` that claims to hold policy `policy_version`, takes the first task
/// it is offered, sends the first transition of its episode and vanishes, as an actor that crashes
/// mid-episode; returns the abandoned task.
pub async fn vanish_mid_episode(
    endpoint: String,
    capabilities: Capabilities,
    policy_version: u64,
) -> Task {
    let mut client = LearnerClient::connect(endpoint).await.expect("connects");
    let reply = client
        .register(RegisterRequest {
            actor_name: "doomed".into(),
            protocol_version: 1,
            capabilities: Some(capabilities),
        })
        .await
        .expect("registers")
        .into_inner();
    let task = loop {
        let next = client
            .next_task(NextTaskRequest {
                actor_id: reply.actor_id,
                policy_version,
            })
            .await
            .expect("NextTask")
            .into_inner();
        match next.reply {
            Some(next_task_reply::Reply::Task(task)) => break task,
            Some(next_task_reply::Reply::Shutdown(_)) => panic!("the run ended before a task"),
            _ => {}
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let mut half = rogue_batch(reply.actor_id, task.task_id, 24);
    half.truncated[0] = false;
    let summary = client
        .push_transitions(tokio_stream::iter(vec![half]))
        .await
        .expect("the first part is accepted")
        .into_inner();
    assert_eq!(summary.transitions_accepted, 1);
    task
}
