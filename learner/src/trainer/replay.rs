//! The replay buffer: a fixed-capacity ring of f32 columns with seeded uniform sampling.
//!
//! Each transition `(s, a, r, s', terminal, truncated)` occupies one row of six columns. Once full,
//! new rows overwrite the oldest. `terminal` marks a true end state (no bootstrap: the target is `r`);
//! `truncated` marks a time limit, which is *not* an end state: the Bellman target still bootstraps
//! from `s'` (`y = r + γ (1 − terminal) V(s')`). Truncation is kept in its own column for bookkeeping.
//!
//! Demonstrations can be pre-loaded ([`ReplayBuffer::preload`]); the paper does not do this, so
//! [`ReplayConfig::preload_demos`] is off by default.

use common::demos::DemoSet;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Replay settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplayConfig {
    /// Transitions kept; older ones are overwritten. SB3: 1,000,000.
    pub capacity: usize,
    /// Whether the orchestrator pre-loads the demonstrations into the buffer. Paper: false.
    pub preload_demos: bool,
    /// Seed of the sampling RNG.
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

/// A batch of transitions as row-major columns (input to [`ReplayBuffer::insert`], output of sampling).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Transitions {
    /// `s`, `n × obs_dim`.
    pub obs: Vec<f32>,
    /// `a`, `n × act_dim`.
    pub actions: Vec<f32>,
    /// `r`, `n`.
    pub rewards: Vec<f32>,
    /// `s'`, `n × obs_dim`.
    pub next_obs: Vec<f32>,
    /// 1.0 where `s'` is a terminal state, else 0.0.
    pub terminal: Vec<f32>,
    /// 1.0 where a time limit ended the episode at `s'`, else 0.0.
    pub truncated: Vec<f32>,
}

impl Transitions {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// The columns in a fixed order with their widths, for generic copying.
    fn columns(&self) -> [&Vec<f32>; 6] {
        [
            &self.obs,
            &self.actions,
            &self.rewards,
            &self.next_obs,
            &self.terminal,
            &self.truncated,
        ]
    }

    fn columns_mut(&mut self) -> [&mut Vec<f32>; 6] {
        [
            &mut self.obs,
            &mut self.actions,
            &mut self.rewards,
            &mut self.next_obs,
            &mut self.terminal,
            &mut self.truncated,
        ]
    }
}

/// Why a batch or a checkpointed buffer was refused; the buffer is left unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// A column of an inserted batch has the wrong number of values.
    #[error("transition batch: {column} has {got} values, expected {expected} for {rows} rows")]
    BatchLength {
        /// The column (`obs`, `actions`, ...).
        column: &'static str,
        /// Values given.
        got: usize,
        /// Values expected for the batch's rows.
        expected: usize,
        /// Rows in the batch.
        rows: usize,
    },
    /// An inserted value is NaN or infinite.
    #[error("transition batch: {column} row {row} is not finite")]
    NotFinite {
        /// The column.
        column: &'static str,
        /// The row within the batch.
        row: usize,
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

const COLUMN_NAMES: [&str; 6] = [
    "obs",
    "actions",
    "rewards",
    "next_obs",
    "terminal",
    "truncated",
];

/// The ring buffer.
#[derive(Debug)]
pub struct ReplayBuffer {
    config: ReplayConfig,
    widths: [usize; 6],
    /// Storage, `capacity × width` per column.
    data: Transitions,
    len: usize,
    head: usize,
    inserted: u64,
    rng: ChaCha8Rng,
}

impl ReplayBuffer {
    /// An empty buffer; memory for all `capacity` rows is reserved up front.
    pub fn new(config: ReplayConfig, obs_dim: usize, act_dim: usize) -> Self {
        let widths = [obs_dim, act_dim, 1, obs_dim, 1, 1];
        let mut data = Transitions::default();
        for (col, w) in data.columns_mut().into_iter().zip(widths) {
            *col = vec![0.0; config.capacity * w];
        }
        let rng = ChaCha8Rng::seed_from_u64(config.seed);
        Self {
            config,
            widths,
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
        let row: usize = self.widths.iter().sum();
        format!(
            "replay buffer: {} rows x {row} f32 = {:.1} MiB, {} used",
            self.config.capacity,
            self.memory_bytes() as f64 / (1024.0 * 1024.0),
            self.len
        )
    }

    /// Appends a batch, overwriting the oldest rows once full. Checks shapes and finiteness first, so
    /// a bad batch changes nothing.
    pub fn insert(&mut self, batch: &Transitions) -> Result<(), ReplayError> {
        let n = batch.len();
        for ((col, column), w) in batch.columns().iter().zip(COLUMN_NAMES).zip(self.widths) {
            if col.len() != n * w {
                return Err(ReplayError::BatchLength {
                    column,
                    got: col.len(),
                    expected: n * w,
                    rows: n,
                });
            }
            if let Some(i) = col.iter().position(|v| !v.is_finite()) {
                return Err(ReplayError::NotFinite { column, row: i / w });
            }
        }
        for row in 0..n {
            let dst = self.head;
            for ((store, src), w) in self
                .data
                .columns_mut()
                .into_iter()
                .zip(batch.columns())
                .zip(self.widths)
            {
                store[dst * w..(dst + 1) * w].copy_from_slice(&src[row * w..(row + 1) * w]);
            }
            self.head = (self.head + 1) % self.config.capacity;
            self.len = (self.len + 1).min(self.config.capacity);
        }
        self.inserted += n as u64;
        Ok(())
    }

    /// Inserts every step of every demonstration episode; an episode's last step is terminal unless it
    /// was truncated.
    pub fn preload(&mut self, demos: &DemoSet) -> Result<(), ReplayError> {
        for episode in &demos.episodes {
            let n = episode.len();
            let truncated: Vec<f32> = episode
                .truncated
                .iter()
                .map(|&t| f32::from(u8::from(t)))
                .collect();
            let mut terminal = vec![0.0; n];
            terminal[n - 1] = 1.0 - truncated[n - 1];
            self.insert(&Transitions {
                obs: episode.obs.clone(),
                actions: episode.actions.clone(),
                rewards: episode.rewards.clone(),
                next_obs: episode.next_obs.clone(),
                terminal,
                truncated,
            })?;
        }
        Ok(())
    }

    /// `batch_size` rows drawn uniformly with replacement; `None` while fewer rows are stored.
    pub fn sample(&mut self, batch_size: usize) -> Option<Transitions> {
        if self.len < batch_size || batch_size == 0 {
            return None;
        }
        let mut out = Transitions::default();
        for (col, w) in out.columns_mut().into_iter().zip(self.widths) {
            col.reserve(batch_size * w);
        }
        for _ in 0..batch_size {
            let i = self.rng.gen_range(0..self.len);
            for ((dst, src), w) in out
                .columns_mut()
                .into_iter()
                .zip(self.data.columns())
                .zip(self.widths)
            {
                dst.extend_from_slice(&src[i * w..(i + 1) * w]);
            }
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
        for ((col, column), w) in data.columns().iter().zip(COLUMN_NAMES).zip(buffer.widths) {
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
