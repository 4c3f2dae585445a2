//! The replay buffer: a fixed-capacity ring of f32 columns with seeded uniform sampling.
//!
//! Each transition `(s, a, r, s', terminal, truncated)` occupies one row of the six
//! [`Transitions`] columns, which are also what goes in and what sampling gives back. Once full,
//! new rows overwrite the oldest. `terminal` marks a true end state (no bootstrap: the target is `r`);
//! `truncated` marks a time limit, which is *not* an end state: the Bellman target still bootstraps
//! from `s'` (`y = r + γ (1 − terminal) V(s')`). Truncation is kept in its own column for bookkeeping.
//!
//! Demonstrations can be pre-loaded ([`ReplayBuffer::preload`]); the paper does not do this, so
//! [`ReplayConfig::preload_demos`] is off by default.

use common::demos::DemoSet;
use common::transitions::{Transitions, TransitionsError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Why a checkpointed buffer could not be restored; nothing is restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The checkpointed columns have other dimensions than the agent.
    #[error(
        "replay columns have obs/act dims {got_obs}/{got_act}, the agent {want_obs}/{want_act}"
    )]
    StoredDims {
        /// Observation width stored.
        got_obs: usize,
        /// Action width stored.
        got_act: usize,
        /// The agent's observation width.
        want_obs: usize,
        /// The agent's action width.
        want_act: usize,
    },
    /// A checkpointed column does not fill the configured capacity.
    #[error("replay column {column} has {got} values, expected {expected}")]
    StoredLength {
        /// The column.
        column: &'static str,
        /// Values stored.
        got: usize,
        /// Values for `capacity` rows.
        expected: usize,
    },
    /// A checkpointed cursor outside the buffer.
    #[error("replay cursor len {len} / head {head} outside capacity {capacity}")]
    Cursor {
        /// Rows in use.
        len: usize,
        /// Next row to write.
        head: usize,
        /// The configured capacity.
        capacity: usize,
    },
}

/// Replay settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplayConfig {
    /// Transitions kept; older ones are overwritten. SB3: 1,000,000.
    pub capacity: usize,
    /// Whether the orchestrator pre-loads the demonstrations into the buffer. Paper: false.
    pub preload_demos: bool,
    /// Seed of the sampling RNG. In a run this is the per-stream seed, mixed with the run
    /// seed (`RunConfig::with_agent_seeds`); default 0.
    pub seed: u64,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self {
            capacity: 1_000_000,
            preload_demos: false,
            seed: 0,
        }
    }
}

/// The ring buffer.
#[derive(Debug)]
pub struct ReplayBuffer {
    config: ReplayConfig,
    /// Storage, `capacity` rows.
    data: Transitions,
    len: usize,
    head: usize,
    inserted: u64,
    rng: ChaCha8Rng,
}

impl ReplayBuffer {
    /// An empty buffer; memory for all `capacity` rows is reserved up front.
    pub fn new(config: ReplayConfig, obs_dim: usize, act_dim: usize) -> Self {
        let data = Transitions::zeros(obs_dim, act_dim, config.capacity);
        let rng = ChaCha8Rng::seed_from_u64(config.seed);
        Self {
            config,
            data,
            len: 0,
            head: 0,
            inserted: 0,
            rng,
        }
    }

    /// Transitions currently stored.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Transitions inserted since creation (including overwritten ones).
    pub fn inserted(&self) -> u64 {
        self.inserted
    }

    /// The settings.
    pub fn config(&self) -> &ReplayConfig {
        &self.config
    }

    /// Bytes held by the columns.
    pub fn memory_bytes(&self) -> usize {
        self.data.columns().iter().map(|c| c.len() * 4).sum()
    }

    /// A one-line memory report, e.g. for the start-up log.
    pub fn memory_report(&self) -> String {
        let row: usize = self.data.widths().iter().sum();
        format!(
            "replay buffer: {} rows x {row} f32 = {:.1} MiB, {} used",
            self.config.capacity,
            self.memory_bytes() as f64 / (1024.0 * 1024.0),
            self.len
        )
    }

    /// Appends a batch, overwriting the oldest rows once full. Checks dimensions, shapes, finiteness
    /// and flags first ([`Transitions::check`]), so a bad batch changes nothing.
    pub fn insert(&mut self, batch: &Transitions) -> Result<(), TransitionsError> {
        let widths = self.data.widths();
        if batch.widths() != widths {
            return Err(TransitionsError::Dims {
                got_obs: batch.obs_dim,
                got_act: batch.act_dim,
                want_obs: self.data.obs_dim,
                want_act: self.data.act_dim,
            });
        }
        batch.check()?;
        let n = batch.len();
        for row in 0..n {
            let dst = self.head;
            for ((store, src), w) in self
                .data
                .columns_mut()
                .into_iter()
                .zip(batch.columns())
                .zip(widths)
            {
                store[dst * w..(dst + 1) * w].copy_from_slice(&src[row * w..(row + 1) * w]);
            }
            self.head = (self.head + 1) % self.config.capacity;
            self.len = (self.len + 1).min(self.config.capacity);
        }
        self.inserted += n as u64;
        Ok(())
    }

    /// Inserts every step of every demonstration episode, flags as stored (an episode read from a
    /// demonstration file ends terminal unless it was truncated).
    pub fn preload(&mut self, demos: &DemoSet) -> Result<(), TransitionsError> {
        demos
            .episodes
            .iter()
            .try_for_each(|episode| self.insert(episode))
    }

    /// `batch_size` rows drawn uniformly with replacement; `None` while fewer rows are stored.
    pub fn sample(&mut self, batch_size: usize) -> Option<Transitions> {
        if self.len < batch_size || batch_size == 0 {
            return None;
        }
        let mut out = Transitions::with_capacity(self.data.obs_dim, self.data.act_dim, batch_size);
        for _ in 0..batch_size {
            let i = self.rng.gen_range(0..self.len);
            out.push_row_of(&self.data, i);
        }
        Some(out)
    }

    /// The ring's position and the sampling RNG, for checkpoints: `(len, head, inserted, rng)`.
    pub fn cursor(&self) -> (usize, usize, u64, &ChaCha8Rng) {
        (self.len, self.head, self.inserted, &self.rng)
    }

    /// The stored columns (all `capacity` rows), for checkpoints.
    pub fn storage(&self) -> &Transitions {
        &self.data
    }

    /// Rebuilds a buffer from checkpointed storage and cursor.
    pub fn restore(
        config: ReplayConfig,
        obs_dim: usize,
        act_dim: usize,
        data: Transitions,
        cursor: (usize, usize, u64, ChaCha8Rng),
    ) -> Result<Self, ReplayError> {
        let mut buffer = Self::new(
            ReplayConfig {
                capacity: 0,
                ..config.clone()
            },
            obs_dim,
            act_dim,
        );
        if (data.obs_dim, data.act_dim) != (obs_dim, act_dim) {
            return Err(ReplayError::StoredDims {
                got_obs: data.obs_dim,
                got_act: data.act_dim,
                want_obs: obs_dim,
                want_act: act_dim,
            });
        }
        let columns = Transitions::COLUMN_NAMES.iter().zip(data.columns());
        for ((&column, col), w) in columns.zip(data.widths()) {
            if col.len() != config.capacity * w {
                return Err(ReplayError::StoredLength {
                    column,
                    got: col.len(),
                    expected: config.capacity * w,
                });
            }
        }
        let (len, head, inserted, rng) = cursor;
        if len > config.capacity || head >= config.capacity.max(1) {
            return Err(ReplayError::Cursor {
                len,
                head,
                capacity: config.capacity,
            });
        }
        buffer.config = config;
        buffer.data = data;
        (buffer.len, buffer.head, buffer.inserted, buffer.rng) = (len, head, inserted, rng);
        Ok(buffer)
    }
}
