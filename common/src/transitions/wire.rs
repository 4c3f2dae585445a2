//! The one conversion between [`Transitions`] and the gRPC message `TransitionBatch`
//! (`proto/windfarm/v1/learner.proto`).
//!
//! A batch is the columns plus a [`BatchHeader`] saying who sent them for which task. On the wire the
//! flags are `bool`s, here `f32`s (0 or 1); the value columns move across without copying.

use super::{flag, Transitions, TransitionsError};
use crate::proto::TransitionBatch;

/// Who sent a batch, for which task, with which policy, at which position in the task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BatchHeader {
    /// The sender's actor id.
    pub actor_id: u64,
    /// The task the transitions belong to.
    pub task_id: u64,
    /// Policy version that chose the actions (0 for the expert and fixed controllers).
    pub policy_version: u64,
    /// Position of the batch within its task, from 0.
    pub sequence: u32,
    /// The agent whose policy chose the actions (the task's; 0 in a single-agent run).
    pub agent: u32,
}

/// Why a wire batch does not convert.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    /// `count` disagrees with the number of rewards.
    #[error("count is {count} but the batch holds {rows} rewards")]
    Count {
        /// The batch's `count` field.
        count: u32,
        /// Rewards it holds.
        rows: usize,
    },
    /// The columns do not fit the batch's dimensions.
    #[error(transparent)]
    Columns(#[from] TransitionsError),
}

impl Transitions {
    /// The columns of `batch` and its header. Checks the shape (not the values: see
    /// [`Transitions::check`]).
    pub fn from_wire(batch: TransitionBatch) -> Result<(BatchHeader, Self), WireError> {
        if batch.count as usize != batch.rewards.len() {
            return Err(WireError::Count {
                count: batch.count,
                rows: batch.rewards.len(),
            });
        }
        let header = BatchHeader {
            actor_id: batch.actor_id,
            task_id: batch.task_id,
            policy_version: batch.policy_version,
            sequence: batch.sequence,
            agent: batch.agent,
        };
        let flags = |values: Vec<bool>| values.into_iter().map(flag).collect();
        let transitions = Self {
            obs_dim: batch.observation_dim as usize,
            act_dim: batch.action_dim as usize,
            obs: batch.observations,
            actions: batch.actions,
            rewards: batch.rewards,
            next_obs: batch.next_observations,
            terminal: flags(batch.terminal),
            truncated: flags(batch.truncated),
        };
        transitions.check_shape()?;
        Ok((header, transitions))
    }

    /// The batch that carries these rows under `header`.
    pub fn into_wire(self, header: BatchHeader) -> TransitionBatch {
        let flags = |values: Vec<f32>| values.into_iter().map(|v| v > 0.5).collect();
        TransitionBatch {
            actor_id: header.actor_id,
            task_id: header.task_id,
            policy_version: header.policy_version,
            sequence: header.sequence,
            agent: header.agent,
            observation_dim: self.obs_dim as u32,
            action_dim: self.act_dim as u32,
            count: self.rewards.len() as u32,
            observations: self.obs,
            actions: self.actions,
            rewards: self.rewards,
            next_observations: self.next_obs,
            truncated: flags(self.truncated),
            terminal: flags(self.terminal),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transitions::StepEnd;

    const HEADER: BatchHeader = BatchHeader {
        actor_id: 3,
        task_id: 17,
        policy_version: 5,
        sequence: 2,
        agent: 1,
    };

    fn rows() -> Transitions {
        let mut rows = Transitions::new(2, 1);
        rows.push(&[0.1, 0.2], &[-0.5], 0.25, &[0.3, 0.4], StepEnd::Continues);
        rows.push(&[0.3, 0.4], &[0.5], -0.25, &[0.5, 0.6], StepEnd::Truncated);
        rows.push(&[0.5, 0.6], &[1.0], 0.0, &[0.7, 0.8], StepEnd::Terminal);
        rows
    }

    #[test]
    fn the_wire_form_carries_every_field_and_converts_back_unchanged() {
        let batch = rows().into_wire(HEADER);
        assert_eq!(
            (
                batch.actor_id,
                batch.task_id,
                batch.policy_version,
                batch.sequence
            ),
            (3, 17, 5, 2)
        );
        assert_eq!(
            (batch.observation_dim, batch.action_dim, batch.count),
            (2, 1, 3)
        );
        assert_eq!(batch.observations, rows().obs);
        assert_eq!(batch.next_observations, rows().next_obs);
        assert_eq!(batch.truncated, [false, true, false]);
        assert_eq!(batch.terminal, [false, false, true]);
        let (header, back) = Transitions::from_wire(batch).unwrap();
        assert_eq!(header, HEADER);
        assert_eq!(back, rows());
    }

    #[test]
    fn a_batch_that_does_not_fit_its_header_is_refused() {
        let mut batch = rows().into_wire(HEADER);
        batch.count = 4;
        assert_eq!(
            Transitions::from_wire(batch.clone())
                .unwrap_err()
                .to_string(),
            "count is 4 but the batch holds 3 rewards"
        );
        batch.count = 3;
        batch.terminal.pop();
        assert_eq!(
            Transitions::from_wire(batch).unwrap_err().to_string(),
            "terminal has 2 values, expected 3 for 3 rows"
        );
    }
}
