//! Transitions as flat f32 columns, the form in which they travel (`TransitionBatch`) and are
//! stored (replay buffer, demonstration set).

use common::proto::TransitionBatch;

/// Consecutive transitions `(s, a, r, s', truncated, terminal)` as row-major columns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransitionColumns {
    /// Length of one observation.
    pub observation_dim: usize,
    /// Length of one action.
    pub action_dim: usize,
    /// `len × observation_dim` values of s_t.
    pub observations: Vec<f32>,
    /// `len × action_dim` values of a_t.
    pub actions: Vec<f32>,
    /// `len` rewards r_t.
    pub rewards: Vec<f32>,
    /// `len × observation_dim` values of s_{t+1}.
    pub next_observations: Vec<f32>,
    /// `len` flags: cut by the time limit after this step (bootstrapped).
    pub truncated: Vec<bool>,
    /// `len` flags: a true terminal state (not bootstrapped).
    pub terminal: Vec<bool>,
}

impl TransitionColumns {
    /// No transitions yet, for the given dimensions.
    pub fn new(observation_dim: usize, action_dim: usize) -> Self {
        Self {
            observation_dim,
            action_dim,
            ..Self::default()
        }
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Appends a batch whose dimensions were validated against these columns.
    pub fn append_batch(&mut self, batch: &TransitionBatch) {
        debug_assert_eq!(batch.observation_dim as usize, self.observation_dim);
        debug_assert_eq!(batch.action_dim as usize, self.action_dim);
        self.observations.extend_from_slice(&batch.observations);
        self.actions.extend_from_slice(&batch.actions);
        self.rewards.extend_from_slice(&batch.rewards);
        self.next_observations
            .extend_from_slice(&batch.next_observations);
        self.truncated.extend_from_slice(&batch.truncated);
        self.terminal.extend_from_slice(&batch.terminal);
    }
}
