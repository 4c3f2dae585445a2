//! Tests of the task board: leases, expiry, staging, commit and re-issue.

use super::*;
use common::proto::TransitionBatch;

const DIMS: Dimensions = Dimensions {
    observation_dim: 2,
    action_dim: 1,
};

/// Stages a wire batch the way the service does: converted once, then handed to the board.
fn stage(
    board: &mut TaskBoard,
    batch: TransitionBatch,
    now: Instant,
) -> Result<StageOutcome, TaskError> {
    let (header, transitions) = Transitions::from_wire(batch).expect("well-formed batch");
    board.stage(header, transitions, now)
}

fn batch(actor_id: u64, task_id: u64, sequence: u32, count: u32) -> TransitionBatch {
    let n = count as usize;
    TransitionBatch {
        actor_id,
        task_id,
        policy_version: 3,
        sequence,
        observation_dim: 2,
        action_dim: 1,
        count,
        observations: vec![sequence as f32; 2 * n],
        actions: vec![0.0; n],
        rewards: vec![1.0; n],
        next_observations: vec![0.0; 2 * n],
        truncated: vec![false; n],
        terminal: vec![false; n],
        agent: 0,
    }
}

fn expert(seed: u64) -> WorkItem {
    WorkItem::expert(AgentTag::default(), seed)
}

#[test]
fn completed_task_yields_batches_in_sequence_order_exactly_once() {
    let mut board = TaskBoard::new(Duration::from_secs(10), DIMS);
    let now = Instant::now();
    board.push(expert(11));
    let task = board.lease_next(5, now, |_| true).unwrap();
    assert_eq!(task.item.episode_seed, 11);
    for sequence in [1, 0, 1] {
        stage(&mut board, batch(5, task.task_id, sequence, 3), now).unwrap();
    }
    let done = board.complete(5, task.task_id, 2).unwrap();
    assert_eq!(done.transitions.len(), 6);
    assert_eq!(done.transitions.obs[..2], [0.0, 0.0]);
    assert_eq!(done.transitions.obs[6..8], [1.0, 1.0]);
    assert_eq!(done.batch_versions, vec![(3, 3), (3, 3)]);
    // A late duplicate after completion is ignored, and the task cannot complete twice.
    let late = stage(&mut board, batch(5, task.task_id, 0, 3), now).unwrap();
    assert_eq!(late, StageOutcome::Duplicate);
    assert!(board.complete(5, task.task_id, 2).is_err());
    assert!(board.is_completed(task.task_id));
}

#[test]
fn a_repeated_sequence_is_a_duplicate() {
    let mut board = TaskBoard::new(Duration::from_secs(10), DIMS);
    let now = Instant::now();
    board.push(expert(1));
    let task = board.lease_next(1, now, |_| true).unwrap();
    assert_eq!(
        stage(&mut board, batch(1, task.task_id, 0, 1), now),
        Ok(StageOutcome::Accepted)
    );
    assert_eq!(
        stage(&mut board, batch(1, task.task_id, 0, 1), now),
        Ok(StageOutcome::Duplicate)
    );
}

#[test]
fn expired_lease_reissues_the_same_work_under_a_new_id_and_drops_its_batches() {
    let lease = Duration::from_secs(2);
    let mut board = TaskBoard::new(lease, DIMS);
    let t0 = Instant::now();
    board.push(expert(42));
    board.push(expert(43));
    let first = board.lease_next(1, t0, |_| true).unwrap();
    stage(&mut board, batch(1, first.task_id, 0, 4), t0).unwrap();
    assert!(board.expire(t0 + Duration::from_secs(1)).is_empty());
    assert_eq!(board.expire(t0 + lease), vec![first.task_id]);
    assert_eq!(board.reissued(), 1);
    // The abandoned work comes first again, with its seed, under a new id.
    let again = board.lease_next(2, t0 + lease, |_| true).unwrap();
    assert_eq!(again.item.episode_seed, 42);
    assert_ne!(again.task_id, first.task_id);
    // The dead actor's batches are refused, its staged ones are gone.
    let refused = stage(&mut board, batch(1, first.task_id, 1, 4), t0 + lease);
    assert!(matches!(refused, Err(TaskError::NotLeased { .. })));
    assert!(matches!(
        board.complete(2, again.task_id, 1),
        Err(TaskError::MissingBatches { received: 0, .. })
    ));
}

#[test]
fn heartbeat_keeps_a_lease_alive() {
    let lease = Duration::from_secs(2);
    let mut board = TaskBoard::new(lease, DIMS);
    let t0 = Instant::now();
    board.push(expert(1));
    board.lease_next(9, t0, |_| true).unwrap();
    board.heartbeat(9, t0 + Duration::from_secs(1));
    assert!(board.expire(t0 + lease).is_empty());
    assert_eq!(board.in_flight(), 1);
}

#[test]
fn another_actor_cannot_push_into_a_task() {
    let mut board = TaskBoard::new(Duration::from_secs(5), DIMS);
    let now = Instant::now();
    board.push(expert(1));
    let task = board.lease_next(1, now, |_| true).unwrap();
    assert!(stage(&mut board, batch(2, task.task_id, 0, 1), now).is_err());
}

#[test]
fn a_batch_of_other_dimensions_is_refused_and_a_task_without_batches_has_the_runs() {
    let mut board = TaskBoard::new(Duration::from_secs(5), DIMS);
    let now = Instant::now();
    board.push(expert(1));
    let task = board.lease_next(1, now, |_| true).unwrap();
    let header = BatchHeader {
        actor_id: 1,
        task_id: task.task_id,
        policy_version: 0,
        sequence: 0,
        agent: 0,
    };
    let narrow = Transitions::zeros(1, 1, 1);
    let err = board.stage(header, narrow, now).unwrap_err();
    assert!(
        err.to_string()
            .contains("obs/act dims 1/1 where 2/1 were expected"),
        "{err}"
    );
    let done = board.complete(1, task.task_id, 0).unwrap();
    assert!(done.transitions.is_empty());
    assert_eq!((done.transitions.obs_dim, done.transitions.act_dim), (2, 1));
}

#[test]
fn lease_next_skips_work_the_actor_cannot_take() {
    let mut board = TaskBoard::new(Duration::from_secs(5), DIMS);
    board.push(expert(1));
    board.push(WorkItem::training(AgentTag::default(), 1, 2));
    let task = board
        .lease_next(1, Instant::now(), WorkItem::is_training)
        .unwrap();
    assert_eq!(task.item.episode_seed, 2);
    assert_eq!(board.queued(), 1);
    assert_eq!(board.outstanding(|i| !i.is_training()), 1);
    let wire = task.to_wire();
    assert_eq!((wire.task_id, wire.episode_seed), (task.task_id, 2));
    assert_eq!(wire.work, Some(task.item.work));
}

#[test]
fn a_task_carries_its_agent_and_refuses_batches_of_another() {
    let mut board = TaskBoard::new(Duration::from_secs(5), DIMS);
    let now = Instant::now();
    let agent = AgentTag {
        index: 2,
        run_seed: 41,
    };
    board.push(WorkItem::training(agent, 1, 7));
    let task = board.lease_next(1, now, |_| true).unwrap();
    let wire = task.to_wire();
    assert_eq!((wire.agent, wire.run_seed), (2, Some(41)));
    let err = stage(&mut board, batch(1, task.task_id, 0, 2), now).unwrap_err();
    assert_eq!(
        err,
        TaskError::WrongAgent {
            task_id: task.task_id,
            task_agent: 2,
            batch_agent: 0
        }
    );
    assert!(err.to_string().contains("serves agent 2"), "{err}");
    let mut own = batch(1, task.task_id, 0, 2);
    own.agent = 2;
    assert_eq!(stage(&mut board, own, now), Ok(StageOutcome::Accepted));
}

#[test]
fn a_closed_board_leases_and_commits_nothing_more() {
    let mut board = TaskBoard::new(Duration::from_secs(5), DIMS);
    let now = Instant::now();
    board.push(expert(1));
    board.push(expert(2));
    board.push(WorkItem::training(AgentTag::default(), 1, 3));
    let task = board.lease_next(1, now, |_| true).unwrap();
    stage(&mut board, batch(1, task.task_id, 0, 2), now).unwrap();
    assert_eq!(board.withdraw(WorkItem::is_training), 1);
    assert_eq!(board.queued(), 1);
    assert_eq!(board.next_expiry(), Some(now + Duration::from_secs(5)));
    board.close();
    assert!(board.lease_next(2, now, |_| true).is_none());
    assert_eq!(
        board.complete(1, task.task_id, 1).unwrap_err(),
        TaskError::Closed {
            task_id: task.task_id
        }
    );
}

#[test]
fn a_demonstration_episode_carries_its_initial_yaw_range_to_the_actor() {
    let tag = AgentTag::default();
    let wide = WorkItem::expert(tag, 4).with_initial_yaws(Some([-45.0, 45.0]));
    let task::Work::CollectExpert(expert) = &wide.work else {
        panic!("an expert episode");
    };
    assert_eq!(expert.initial_yaw_range_deg, vec![-45.0, 45.0]);
    assert_eq!(
        WorkItem::expert(tag, 4).with_initial_yaws(None),
        WorkItem::expert(tag, 4)
    );
    let training = WorkItem::training(tag, 1, 4);
    assert_eq!(
        training.clone().with_initial_yaws(Some([-45.0, 45.0])),
        training
    );
}
