//! The gRPC service's task side over a real loopback socket: registration, leases, validation
//! with the right status codes, exactly-once commits, re-issue of an abandoned task, the events
//! handed to the orchestrator and a closed board. Weight broadcast and remote inference:
//! `service_weights.rs`.

mod service_harness;

use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use common::proto::learner_client::LearnerClient;
use common::proto::{
    next_task_reply, task, EpisodeReport, NextTaskRequest, StatusRequest, TransitionBatch,
};
use learner::service::state::{CompletedEpisode, RunEvent};
use learner::service::task_board::{AgentTag, WorkItem};
use service_harness::{register, start};
use tonic::transport::Channel;

/// The next committed episode the service reported, waiting at most `limit`.
fn next_committed(events: &Receiver<RunEvent>, limit: Duration) -> Option<CompletedEpisode> {
    let deadline = Instant::now() + limit;
    loop {
        let left = deadline.checked_duration_since(Instant::now())?;
        if let RunEvent::EpisodeCommitted(episode) = events.recv_timeout(left).ok()? {
            return Some(*episode);
        }
    }
}

fn batch(
    actor_id: u64,
    task_id: u64,
    sequence: u32,
    count: usize,
    obs: usize,
    act: usize,
) -> TransitionBatch {
    TransitionBatch {
        actor_id,
        task_id,
        policy_version: 0,
        sequence,
        observation_dim: obs as u32,
        action_dim: act as u32,
        count: count as u32,
        observations: vec![0.25; count * obs],
        actions: vec![-0.5; count * act],
        rewards: vec![0.01; count],
        next_observations: vec![0.5; count * obs],
        truncated: (0..count).map(|i| i + 1 == count).collect(),
        terminal: vec![false; count],
        agent: 0,
    }
}

async fn lease_task(client: &mut LearnerClient<Channel>, actor_id: u64) -> u64 {
    let reply = client
        .next_task(NextTaskRequest {
            actor_id,
            policy_version: 0,
        })
        .await
        .unwrap()
        .into_inner();
    match reply.reply {
        Some(next_task_reply::Reply::Task(t)) => {
            assert!(matches!(t.work, Some(task::Work::CollectExpert(_))));
            t.task_id
        }
        other => panic!("expected a task, got {other:?}"),
    }
}

#[tokio::test]
async fn malformed_batches_are_refused_and_good_ones_commit_exactly_once() {
    let mut h = start(Duration::from_secs(30)).await;
    let (actor, obs, act) = register(&mut h.client).await;
    assert_eq!((obs, act), (24, 4));
    h.state.enqueue([WorkItem::expert(AgentTag::default(), 99)]);
    let task_id = lease_task(&mut h.client, actor).await;

    // Good batches 0 and 1, with 1 sent twice (a retried stream).
    let good = vec![
        batch(actor, task_id, 0, 5, obs, act),
        batch(actor, task_id, 1, 3, obs, act),
        batch(actor, task_id, 1, 3, obs, act),
    ];
    let summary = h
        .client
        .push_transitions(tokio_stream::iter(good))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(
        (
            summary.batches_accepted,
            summary.transitions_accepted,
            summary.batches_duplicate
        ),
        (2, 8, 1)
    );

    // NaN, wrong dimension, unknown task, unknown actor: each refused with its own status.
    let mut nan = batch(actor, task_id, 2, 1, obs, act);
    nan.rewards[0] = f32::NAN;
    let mut wrong_dim = batch(actor, task_id, 2, 1, obs, act);
    wrong_dim.observation_dim = 23;
    let unknown_task = batch(actor, 12345, 0, 1, obs, act);
    let unknown_actor = batch(777, task_id, 2, 1, obs, act);
    let cases = [
        (nan, tonic::Code::InvalidArgument, "rewards[0] is NaN"),
        (
            wrong_dim,
            tonic::Code::InvalidArgument,
            "observation_dim is 23",
        ),
        (
            unknown_task,
            tonic::Code::FailedPrecondition,
            "task 12345 is not leased",
        ),
        (
            unknown_actor,
            tonic::Code::FailedPrecondition,
            "actor 777 is not registered",
        ),
    ];
    for (bad, code, text) in cases {
        let status = h
            .client
            .push_transitions(tokio_stream::iter(vec![bad]))
            .await
            .expect_err("bad batch must be refused");
        assert_eq!(status.code(), code, "{}", status.message());
        assert!(status.message().contains(text), "{}", status.message());
    }

    // A report claiming 3 batches is refused (only 2 arrived); the truthful one commits 8.
    let mut report = EpisodeReport {
        actor_id: actor,
        task_id,
        steps: 8,
        batches_sent: 3,
        ..Default::default()
    };
    let status = h.client.report_episode(report.clone()).await.unwrap_err();
    assert_eq!(status.code(), tonic::Code::FailedPrecondition);
    report.batches_sent = 2;
    let ack = h
        .client
        .report_episode(report.clone())
        .await
        .unwrap()
        .into_inner();
    assert_eq!(ack.transitions_committed, 8);
    // Retrying the report commits nothing more.
    let again = h.client.report_episode(report).await.unwrap().into_inner();
    assert_eq!(again.transitions_committed, 0);

    let episode = next_committed(&h.events, Duration::from_secs(5)).expect("committed");
    assert_eq!(episode.task.transitions.len(), 8);
    assert_eq!(episode.task.item.episode_seed, 99);
    assert!(
        next_committed(&h.events, Duration::from_millis(300)).is_none(),
        "exactly one episode delivered"
    );
    let status = h
        .client
        .status(StatusRequest::default())
        .await
        .unwrap()
        .into_inner();
    assert_eq!(status.transitions_received, 8);
    assert_eq!(status.episodes_completed, 1);
    assert_eq!(status.batches_rejected, 4);
}

#[tokio::test]
async fn an_abandoned_task_is_reissued_and_its_transitions_never_commit() {
    let mut h = start(Duration::from_millis(300)).await;
    let (dead, obs, act) = register(&mut h.client).await;
    h.state.enqueue([WorkItem::expert(AgentTag::default(), 5)]);
    let abandoned = lease_task(&mut h.client, dead).await;
    h.client
        .push_transitions(tokio_stream::iter(vec![batch(
            dead, abandoned, 0, 4, obs, act,
        )]))
        .await
        .unwrap();
    // The actor dies; after its lease another actor gets the same work under a new id.
    tokio::time::sleep(Duration::from_millis(400)).await;
    let (alive, _, _) = register(&mut h.client).await;
    let reissued = lease_task(&mut h.client, alive).await;
    assert_ne!(reissued, abandoned);
    assert_eq!(h.state.counters.status().tasks_reissued, 1);
    h.client
        .push_transitions(tokio_stream::iter(vec![batch(
            alive, reissued, 0, 6, obs, act,
        )]))
        .await
        .unwrap();
    let report = EpisodeReport {
        actor_id: alive,
        task_id: reissued,
        steps: 6,
        batches_sent: 1,
        ..Default::default()
    };
    h.client.report_episode(report).await.unwrap();
    let episode = next_committed(&h.events, Duration::from_secs(5)).expect("committed");
    assert_eq!(episode.task.transitions.len(), 6);
    assert_eq!(episode.task.item.episode_seed, 5);
    assert_eq!(h.state.counters.status().transitions_received, 6);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_actor_without_work_is_reported_and_gets_the_episode_the_orchestrator_queues() {
    let mut h = start(Duration::from_secs(30)).await;
    let (actor, _, _) = register(&mut h.client).await;
    let ask = |mut client: LearnerClient<Channel>| async move {
        client
            .next_task(NextTaskRequest {
                actor_id: actor,
                policy_version: 2,
            })
            .await
            .unwrap()
            .into_inner()
            .reply
    };
    let pending = tokio::spawn(ask(h.client.clone()));
    // The handler decides nothing: it tells the orchestrator who asked, holding which policy.
    let events = tokio::task::spawn_blocking(move || {
        let first = h.events.recv_timeout(Duration::from_secs(5)).unwrap();
        let second = h.events.recv_timeout(Duration::from_secs(5)).unwrap();
        (first, second, h)
    });
    let (first, second, h) = events.await.unwrap();
    assert!(
        matches!(first, RunEvent::ActorRegistered { actor_id } if actor_id == actor),
        "{first:?}"
    );
    assert!(
        matches!(second, RunEvent::WorkWanted { actor_id, policy_version: 2 } if actor_id == actor),
        "{second:?}"
    );
    // The orchestrator's answer: a training episode. The waiting call (or, on a slow machine, the
    // actor's next one) leases it.
    h.state
        .enqueue([WorkItem::training(AgentTag::default(), 1, 31)]);
    let mut reply = pending.await.unwrap();
    if matches!(reply, Some(next_task_reply::Reply::Wait(_))) {
        reply = ask(h.client.clone()).await;
    }
    match reply {
        Some(next_task_reply::Reply::Task(t)) => {
            assert_eq!(t.episode_seed, 31);
            assert!(
                matches!(t.work, Some(task::Work::CollectTraining(ref c)) if c.min_policy_version == 1),
                "{t:?}"
            );
        }
        other => panic!("expected the queued training task, got {other:?}"),
    }
}

#[tokio::test]
async fn a_closed_board_commits_nothing_and_asks_actors_to_wait() {
    let mut h = start(Duration::from_secs(30)).await;
    let (actor, obs, act) = register(&mut h.client).await;
    h.state.enqueue([WorkItem::expert(AgentTag::default(), 3)]);
    let task_id = lease_task(&mut h.client, actor).await;
    h.client
        .push_transitions(tokio_stream::iter(vec![batch(
            actor, task_id, 0, 4, obs, act,
        )]))
        .await
        .unwrap();
    // What the orchestrator does first when told to stop.
    h.state.board().close();
    let report = EpisodeReport {
        actor_id: actor,
        task_id,
        steps: 4,
        batches_sent: 1,
        ..Default::default()
    };
    let status = h.client.report_episode(report).await.unwrap_err();
    assert_eq!(
        status.code(),
        tonic::Code::Unavailable,
        "{}",
        status.message()
    );
    assert!(
        status.message().contains("stopping"),
        "{}",
        status.message()
    );
    let reply = h
        .client
        .next_task(NextTaskRequest {
            actor_id: actor,
            policy_version: 0,
        })
        .await
        .unwrap()
        .into_inner();
    match reply.reply {
        Some(next_task_reply::Reply::Wait(wait)) => assert!(wait.reason.contains("stopping")),
        other => panic!("expected Wait, got {other:?}"),
    }
    assert!(next_committed(&h.events, Duration::from_millis(300)).is_none());
    assert_eq!(h.state.counters.status().transitions_received, 0);
}
