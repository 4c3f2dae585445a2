//! Checks every incoming message before it touches the learner's state. A refused message changes
//! nothing; its status says what was wrong so that the sender can fix it.
//!
//! * `INVALID_ARGUMENT`: the message is malformed by itself (dimensions, lengths, non-finite values,
//!   actions outside [-1, 1]).
//! * `FAILED_PRECONDITION`: well formed but out of place (unknown actor, protocol version mismatch).

use common::proto::{ActRequest, EpisodeReport, TransitionBatch};
use tonic::Status;

/// The dimensions every message of this run must have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dimensions {
    /// Observation length.
    pub observation_dim: usize,
    /// Action length.
    pub action_dim: usize,
}

/// Slack allowed on the [-1, 1] action bounds for float rounding in other languages.
const ACTION_BOUND_SLACK: f32 = 1e-4;

/// Validates a transition batch's shape and values against the run's dimensions.
pub fn check_batch(batch: &TransitionBatch, dims: Dimensions) -> Result<(), Status> {
    let context = || format!("batch {} of task {}", batch.sequence, batch.task_id);
    if batch.observation_dim as usize != dims.observation_dim {
        return Err(Status::invalid_argument(format!(
            "{}: observation_dim is {} but this run's observations have {} values",
            context(),
            batch.observation_dim,
            dims.observation_dim
        )));
    }
    if batch.action_dim as usize != dims.action_dim {
        return Err(Status::invalid_argument(format!(
            "{}: action_dim is {} but this run's actions have {} values",
            context(),
            batch.action_dim,
            dims.action_dim
        )));
    }
    let count = batch.count as usize;
    if count == 0 {
        return Err(Status::invalid_argument(format!(
            "{}: count is 0",
            context()
        )));
    }
    let columns: [(&str, usize, usize); 6] = [
        (
            "observations",
            batch.observations.len(),
            count * dims.observation_dim,
        ),
        ("actions", batch.actions.len(), count * dims.action_dim),
        ("rewards", batch.rewards.len(), count),
        (
            "next_observations",
            batch.next_observations.len(),
            count * dims.observation_dim,
        ),
        ("truncated", batch.truncated.len(), count),
        ("terminal", batch.terminal.len(), count),
    ];
    for (name, got, want) in columns {
        if got != want {
            return Err(Status::invalid_argument(format!(
                "{}: {name} has {got} values, expected {want} (count {count})",
                context()
            )));
        }
    }
    for (name, values) in [
        ("observations", &batch.observations),
        ("actions", &batch.actions),
        ("rewards", &batch.rewards),
        ("next_observations", &batch.next_observations),
    ] {
        check_finite(values, name, &context)?;
    }
    if let Some(i) = batch
        .actions
        .iter()
        .position(|a| a.abs() > 1.0 + ACTION_BOUND_SLACK)
    {
        return Err(Status::invalid_argument(format!(
            "{}: actions[{i}] = {} lies outside [-1, 1]",
            context(),
            batch.actions[i]
        )));
    }
    Ok(())
}

/// Validates an inference request against the run's observation length.
pub fn check_act(request: &ActRequest, dims: Dimensions) -> Result<(), Status> {
    if request.observation_dim as usize != dims.observation_dim {
        return Err(Status::invalid_argument(format!(
            "Act: observation_dim is {} but this run's observations have {} values",
            request.observation_dim, dims.observation_dim
        )));
    }
    let want = request.count as usize * dims.observation_dim;
    if request.count == 0 || request.observations.len() != want {
        return Err(Status::invalid_argument(format!(
            "Act: {} observation values for count {} (expected {want}, count >= 1)",
            request.observations.len(),
            request.count
        )));
    }
    check_finite(&request.observations, "observations", &|| "Act".to_string())
}

/// Validates the per-step series of an episode report: when present, the farm powers have one
/// value per step and the yaws one per step and turbine (the action dimension).
pub fn check_report(report: &EpisodeReport, dims: Dimensions) -> Result<(), Status> {
    let context = || format!("report of task {}", report.task_id);
    if !report.yaw_deg.len().is_multiple_of(dims.action_dim.max(1)) {
        return Err(Status::invalid_argument(format!(
            "{}: yaw_deg has {} values, not a whole number of steps of {} turbines",
            context(),
            report.yaw_deg.len(),
            dims.action_dim
        )));
    }
    let steps = report.steps as usize;
    for (name, len) in [
        ("farm_power_w", report.farm_power_w.len()),
        ("baseline_power_w", report.baseline_power_w.len()),
        ("yaw_deg", report.yaw_deg.len() / dims.action_dim.max(1)),
    ] {
        if len != 0 && len != steps {
            return Err(Status::invalid_argument(format!(
                "{}: {name} covers {len} steps, the episode has {steps}",
                context()
            )));
        }
    }
    let powers: Vec<f32> = report
        .farm_power_w
        .iter()
        .chain(&report.baseline_power_w)
        .map(|p| *p as f32)
        .collect();
    check_finite(&powers, "farm powers", &context)?;
    check_finite(&report.yaw_deg, "yaw_deg", &context)
}

fn check_finite(values: &[f32], name: &str, context: &dyn Fn() -> String) -> Result<(), Status> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(Status::invalid_argument(format!(
            "{}: {name}[{i}] is {} (values must be finite)",
            context(),
            values[i]
        ))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DIMS: Dimensions = Dimensions {
        observation_dim: 3,
        action_dim: 2,
    };

    fn good_batch(count: usize) -> TransitionBatch {
        TransitionBatch {
            actor_id: 1,
            task_id: 7,
            policy_version: 0,
            sequence: 0,
            observation_dim: 3,
            action_dim: 2,
            count: count as u32,
            observations: vec![0.1; count * 3],
            actions: vec![0.5; count * 2],
            rewards: vec![0.0; count],
            next_observations: vec![0.2; count * 3],
            truncated: vec![false; count],
            terminal: vec![false; count],
            agent: 0,
        }
    }

    fn refusal(batch: &TransitionBatch) -> Status {
        check_batch(batch, DIMS).expect_err("batch must be refused")
    }

    #[test]
    fn a_well_formed_batch_passes() {
        check_batch(&good_batch(4), DIMS).unwrap();
    }

    #[test]
    fn wrong_dimension_is_named() {
        let mut batch = good_batch(2);
        batch.observation_dim = 4;
        let status = refusal(&batch);
        assert_eq!(status.code(), tonic::Code::InvalidArgument);
        assert!(
            status.message().contains("observation_dim is 4"),
            "{}",
            status.message()
        );
    }

    #[test]
    fn short_column_is_named() {
        let mut batch = good_batch(2);
        batch.rewards.pop();
        assert!(refusal(&batch)
            .message()
            .contains("rewards has 1 values, expected 2"));
    }

    #[test]
    fn nan_is_located() {
        let mut batch = good_batch(2);
        batch.next_observations[4] = f32::NAN;
        assert!(refusal(&batch)
            .message()
            .contains("next_observations[4] is NaN"));
    }

    #[test]
    fn action_out_of_bounds_is_refused() {
        let mut batch = good_batch(1);
        batch.actions[1] = 1.5;
        assert!(refusal(&batch).message().contains("actions[1] = 1.5"));
    }

    #[test]
    fn empty_batch_is_refused() {
        assert!(refusal(&good_batch(0)).message().contains("count is 0"));
    }

    #[test]
    fn report_series_must_cover_every_step() {
        let mut report = EpisodeReport {
            task_id: 4,
            steps: 2,
            farm_power_w: vec![1.0, 2.0],
            baseline_power_w: vec![1.0, 2.0],
            yaw_deg: vec![0.0; 4],
            ..Default::default()
        };
        check_report(&report, DIMS).unwrap();
        report.yaw_deg.pop();
        let status = check_report(&report, DIMS).unwrap_err();
        assert!(
            status.message().contains("yaw_deg has 3 values"),
            "{status}"
        );
        report.yaw_deg = vec![0.0; 6];
        assert!(check_report(&report, DIMS)
            .unwrap_err()
            .message()
            .contains("yaw_deg covers 3 steps"));
        report.yaw_deg.clear();
        report.baseline_power_w[1] = f64::NAN;
        assert!(check_report(&report, DIMS).is_err());
        report.baseline_power_w = Vec::new();
        check_report(&report, DIMS).unwrap();
    }

    #[test]
    fn act_request_checks_length_and_values() {
        let mut request = ActRequest {
            actor_id: 1,
            observation_dim: 3,
            count: 2,
            observations: vec![0.0; 6],
            deterministic: true,
            agent: 0,
        };
        check_act(&request, DIMS).unwrap();
        request.observations[5] = f32::INFINITY;
        assert!(check_act(&request, DIMS).is_err());
        request.observations.pop();
        assert!(check_act(&request, DIMS).is_err());
    }
}
