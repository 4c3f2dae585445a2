//! Transition columns: the one form in which steps `(s, a, r, s', terminal, truncated)` travel
//! through the system, from the actor's batches over the learner's task board to the replay buffer
//! and the demonstration files.
//!
//! [`Transitions`] holds `n` rows as six row-major `f32` columns plus the two dimensions that give
//! their widths: `obs` and `next_obs` are `n × obs_dim`, `actions` `n × act_dim`, `rewards`,
//! `terminal` and `truncated` one value per row.
//!
//! # The two flags
//! * `terminal`: `s'` is a true end state; nothing follows, so learners do not bootstrap from it
//!   (`y = r + γ (1 − terminal) V(s')`). The wind-farm environment never sets it.
//! * `truncated`: a time limit ended the episode at `s'`. That is *not* an end state: the value of
//!   `s'` still counts and learners still bootstrap from it.
//!
//! Both are stored as `f32`, exactly `0.0` (no) or `1.0` (yes), so that the replay buffer can copy
//! sampled rows straight into the Bellman target's tensors and checkpoints keep them as `f32` tensors
//! beside the other columns. Anything else is refused by [`Transitions::check`].
//!
//! The wire form is the gRPC message `TransitionBatch`; [`wire`] converts between the two.

use thiserror::Error;

pub mod wire;

/// Why transition columns are unusable.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TransitionsError {
    /// A column's length does not fit the row count and the dimensions.
    #[error("{column} has {got} values, expected {want} for {rows} rows")]
    Shape {
        /// The column (`obs`, `actions`, `rewards`, `next_obs`, `terminal`, `truncated`).
        column: &'static str,
        /// Values it holds.
        got: usize,
        /// Values it should hold.
        want: usize,
        /// Rows (the length of `rewards`).
        rows: usize,
    },
    /// A value is NaN or infinite.
    #[error("{column} row {row} is not finite")]
    NonFinite {
        /// The column.
        column: &'static str,
        /// The row holding the value.
        row: usize,
    },
    /// A flag is neither 0 nor 1.
    #[error("{column} flag of row {row} is {value}, not 0 or 1")]
    Flag {
        /// `terminal` or `truncated`.
        column: &'static str,
        /// The row.
        row: usize,
        /// The value found.
        value: f32,
    },
    /// Two sets of columns with different dimensions were combined.
    #[error("obs/act dims {got_obs}/{got_act} where {want_obs}/{want_act} were expected")]
    Dims {
        /// Observation dimension found.
        got_obs: usize,
        /// Action dimension found.
        got_act: usize,
        /// Observation dimension expected.
        want_obs: usize,
        /// Action dimension expected.
        want_act: usize,
    },
}

/// How a step ended, for [`Transitions::push`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepEnd {
    /// The episode goes on after this step.
    Continues,
    /// `s'` is a true end state (`terminal = 1`).
    Terminal,
    /// A time limit ended the episode at `s'` (`truncated = 1`).
    Truncated,
}

impl StepEnd {
    /// [`StepEnd::Truncated`] when the time limit was reached, else [`StepEnd::Continues`]: how every
    /// step of an environment without end states ends.
    pub fn time_limit(reached: bool) -> Self {
        if reached {
            Self::Truncated
        } else {
            Self::Continues
        }
    }
}

/// Rows of transitions as row-major `f32` columns (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Transitions {
    /// Length of one observation.
    pub obs_dim: usize,
    /// Length of one action.
    pub act_dim: usize,
    /// `s`, `n × obs_dim`.
    pub obs: Vec<f32>,
    /// `a`, `n × act_dim`.
    pub actions: Vec<f32>,
    /// `r`, one per row.
    pub rewards: Vec<f32>,
    /// `s'`, `n × obs_dim`.
    pub next_obs: Vec<f32>,
    /// 1.0 where `s'` is a terminal state, else 0.0.
    pub terminal: Vec<f32>,
    /// 1.0 where a time limit ended the episode at `s'`, else 0.0.
    pub truncated: Vec<f32>,
}

impl Transitions {
    /// The columns' names, in the order of [`Self::columns`] and [`Self::widths`].
    pub const COLUMN_NAMES: [&'static str; 6] = [
        "obs",
        "actions",
        "rewards",
        "next_obs",
        "terminal",
        "truncated",
    ];

    /// No rows yet.
    pub fn new(obs_dim: usize, act_dim: usize) -> Self {
        Self::with_capacity(obs_dim, act_dim, 0)
    }

    /// No rows yet, with room for `rows` without reallocating.
    pub fn with_capacity(obs_dim: usize, act_dim: usize, rows: usize) -> Self {
        let mut empty = Self {
            obs_dim,
            act_dim,
            obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            next_obs: Vec::new(),
            terminal: Vec::new(),
            truncated: Vec::new(),
        };
        let widths = empty.widths();
        for (column, width) in empty.columns_mut().into_iter().zip(widths) {
            column.reserve_exact(rows * width);
        }
        empty
    }

    /// `rows` rows of zeros (storage to be overwritten, e.g. a ring buffer).
    pub fn zeros(obs_dim: usize, act_dim: usize, rows: usize) -> Self {
        let mut zeros = Self::new(obs_dim, act_dim);
        let widths = zeros.widths();
        for (column, width) in zeros.columns_mut().into_iter().zip(widths) {
            *column = vec![0.0; rows * width];
        }
        zeros
    }

    /// Number of rows (the length of `rewards`).
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Values per row of each column, in [`Self::COLUMN_NAMES`] order.
    pub fn widths(&self) -> [usize; 6] {
        [self.obs_dim, self.act_dim, 1, self.obs_dim, 1, 1]
    }

    /// The columns, in [`Self::COLUMN_NAMES`] order.
    pub fn columns(&self) -> [&Vec<f32>; 6] {
        [
            &self.obs,
            &self.actions,
            &self.rewards,
            &self.next_obs,
            &self.terminal,
            &self.truncated,
        ]
    }

    /// The columns, mutably, in [`Self::COLUMN_NAMES`] order.
    pub fn columns_mut(&mut self) -> [&mut Vec<f32>; 6] {
        [
            &mut self.obs,
            &mut self.actions,
            &mut self.rewards,
            &mut self.next_obs,
            &mut self.terminal,
            &mut self.truncated,
        ]
    }

    /// Appends one row. `obs` and `next_obs` must hold `obs_dim` values and `action` `act_dim`
    /// ([`Self::check`] finds it if they do not).
    pub fn push(
        &mut self,
        obs: &[f32],
        action: &[f32],
        reward: f32,
        next_obs: &[f32],
        end: StepEnd,
    ) {
        self.obs.extend_from_slice(obs);
        self.actions.extend_from_slice(action);
        self.rewards.push(reward);
        self.next_obs.extend_from_slice(next_obs);
        self.terminal.push(flag(end == StepEnd::Terminal));
        self.truncated.push(flag(end == StepEnd::Truncated));
    }

    /// Appends row `row` of `src`, which must have the same dimensions (a sampler's gather).
    pub fn push_row_of(&mut self, src: &Transitions, row: usize) {
        let widths = src.widths();
        for ((dst, col), w) in self
            .columns_mut()
            .into_iter()
            .zip(src.columns())
            .zip(widths)
        {
            dst.extend_from_slice(&col[row * w..(row + 1) * w]);
        }
    }

    /// Appends every row of `other`, which must have the same dimensions.
    pub fn append(&mut self, other: &Transitions) -> Result<(), TransitionsError> {
        if (other.obs_dim, other.act_dim) != (self.obs_dim, self.act_dim) {
            return Err(TransitionsError::Dims {
                got_obs: other.obs_dim,
                got_act: other.act_dim,
                want_obs: self.obs_dim,
                want_act: self.act_dim,
            });
        }
        for (column, more) in self.columns_mut().into_iter().zip(other.columns()) {
            column.extend_from_slice(more);
        }
        Ok(())
    }

    /// Moves the rows out, leaving no rows with the same dimensions and capacity.
    pub fn take(&mut self) -> Self {
        let next = Self::with_capacity(self.obs_dim, self.act_dim, self.len());
        std::mem::replace(self, next)
    }

    /// Sets the `terminal` column as the rows of one whole episode: only the last row can be
    /// terminal, and it is unless a time limit truncated it. No-op without rows.
    pub fn close_episode(&mut self) {
        self.terminal.fill(0.0);
        if let (Some(terminal), Some(truncated)) = (self.terminal.last_mut(), self.truncated.last())
        {
            *terminal = 1.0 - truncated;
        }
    }

    /// Checks that every column's length fits the row count and the dimensions.
    pub fn check_shape(&self) -> Result<(), TransitionsError> {
        let rows = self.len();
        let columns = Self::COLUMN_NAMES.iter().zip(self.columns());
        for ((&column, values), width) in columns.zip(self.widths()) {
            if values.len() != rows * width {
                return Err(TransitionsError::Shape {
                    column,
                    got: values.len(),
                    want: rows * width,
                    rows,
                });
            }
        }
        Ok(())
    }

    /// [`Self::check_shape`], then that every value is finite and every flag 0 or 1.
    pub fn check(&self) -> Result<(), TransitionsError> {
        self.check_shape()?;
        let columns = Self::COLUMN_NAMES.iter().zip(self.columns());
        for ((&column, values), width) in columns.zip(self.widths()) {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(TransitionsError::NonFinite {
                    column,
                    row: i / width,
                });
            }
        }
        for (column, values) in [("terminal", &self.terminal), ("truncated", &self.truncated)] {
            if let Some(row) = values.iter().position(|&v| v != 0.0 && v != 1.0) {
                return Err(TransitionsError::Flag {
                    column,
                    row,
                    value: values[row],
                });
            }
        }
        Ok(())
    }
}

/// A flag as stored in the columns.
fn flag(set: bool) -> f32 {
    if set {
        1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn three_rows() -> Transitions {
        let mut rows = Transitions::new(2, 1);
        rows.push(&[0.0, 0.5], &[0.1], 1.0, &[1.0, 0.5], StepEnd::Continues);
        rows.push(&[1.0, 0.5], &[0.2], 2.0, &[2.0, 0.5], StepEnd::Continues);
        rows.push(&[2.0, 0.5], &[0.3], 3.0, &[3.0, 0.5], StepEnd::Truncated);
        rows
    }

    #[test]
    fn push_fills_every_column_row_by_row() {
        let rows = three_rows();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows.obs, [0.0, 0.5, 1.0, 0.5, 2.0, 0.5]);
        assert_eq!(rows.actions, [0.1, 0.2, 0.3]);
        assert_eq!(rows.next_obs[4..], [3.0, 0.5]);
        assert_eq!(rows.terminal, [0.0; 3]);
        assert_eq!(rows.truncated, [0.0, 0.0, 1.0]);
        rows.check().unwrap();
        let mut ended = Transitions::new(1, 1);
        ended.push(&[0.0], &[0.0], 0.0, &[0.0], StepEnd::Terminal);
        assert_eq!((ended.terminal[0], ended.truncated[0]), (1.0, 0.0));
    }

    #[test]
    fn time_limit_maps_to_truncation() {
        assert_eq!(StepEnd::time_limit(true), StepEnd::Truncated);
        assert_eq!(StepEnd::time_limit(false), StepEnd::Continues);
    }

    #[test]
    fn append_and_take_keep_rows_in_order() {
        let mut all = three_rows();
        all.append(&three_rows()).unwrap();
        assert_eq!(all.len(), 6);
        assert_eq!(all.rewards, [1.0, 2.0, 3.0, 1.0, 2.0, 3.0]);
        let taken = all.take();
        assert_eq!(taken.len(), 6);
        assert!(all.is_empty());
        assert_eq!((all.obs_dim, all.act_dim), (2, 1));
        let err = all.append(&Transitions::new(3, 1)).unwrap_err();
        assert_eq!(err.to_string(), "obs/act dims 3/1 where 2/1 were expected");
    }

    #[test]
    fn close_episode_marks_an_untruncated_end_terminal() {
        let mut timed_out = three_rows();
        timed_out.close_episode();
        assert_eq!(timed_out.terminal, [0.0; 3]);
        let mut ended = three_rows();
        ended.truncated[2] = 0.0;
        ended.terminal[0] = 1.0;
        ended.close_episode();
        assert_eq!(ended.terminal, [0.0, 0.0, 1.0]);
        Transitions::new(1, 1).close_episode();
    }

    #[test]
    fn check_names_the_column_and_the_row() {
        let mut short = three_rows();
        short.next_obs.pop();
        assert_eq!(
            short.check().unwrap_err().to_string(),
            "next_obs has 5 values, expected 6 for 3 rows"
        );
        let mut nan = three_rows();
        nan.obs[3] = f32::NAN;
        assert_eq!(
            nan.check().unwrap_err().to_string(),
            "obs row 1 is not finite"
        );
        let mut half = three_rows();
        half.terminal[2] = 0.5;
        assert_eq!(
            half.check().unwrap_err().to_string(),
            "terminal flag of row 2 is 0.5, not 0 or 1"
        );
        assert!(half.check_shape().is_ok(), "shape alone is fine");
    }

    #[test]
    fn zeros_and_capacity_have_the_widths_of_the_dims() {
        let zeros = Transitions::zeros(3, 2, 4);
        assert_eq!(zeros.len(), 4);
        assert_eq!(zeros.columns().map(|c| c.len()), [12, 8, 4, 12, 4, 4]);
        zeros.check().unwrap();
        let room = Transitions::with_capacity(3, 2, 4);
        assert!(room.is_empty() && room.obs.capacity() >= 12);
    }
}
