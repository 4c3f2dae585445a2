//! The demonstrations as one table of rows that online training samples from.
//!
//! A draw is a pure function of the sampler's seed and a key (the update number and a purpose
//! tag), so the draws need no state of their own: a resumed run draws exactly what the
//! uninterrupted one would have, and checkpoints stay as they are.

use common::demos::DemoSet;
use common::seeds::mix64;
use common::transitions::Transitions;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What a draw is for; each purpose gets other rows for the same update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DrawPurpose {
    /// The demonstration share of an online batch.
    BatchShare,
    /// The rows of the behaviour-cloning term.
    CloningTerm,
    /// A critic-only soft Bellman update before online training.
    CriticPretraining,
}

/// Every demonstration step, ready for sampling.
#[derive(Debug, Clone)]
pub struct DemoRows {
    rows: Transitions,
    seed: u64,
}

impl DemoRows {
    /// The steps of `demos` in file order; `None` when there are none.
    pub fn new(demos: &DemoSet, seed: u64) -> Option<Self> {
        let mut rows = Transitions::new(demos.obs_dim, demos.act_dim);
        for episode in &demos.episodes {
            rows.append(episode).ok()?;
        }
        (!rows.is_empty()).then_some(Self { rows, seed })
    }

    /// All rows.
    pub fn all(&self) -> &Transitions {
        &self.rows
    }

    /// `n` rows drawn uniformly with replacement for `(purpose, index)`.
    pub fn sample(&self, n: usize, purpose: DrawPurpose, index: u64) -> Transitions {
        let key = mix64(self.seed ^ mix64(index.wrapping_mul(4).wrapping_add(purpose as u64)));
        let mut rng = ChaCha8Rng::seed_from_u64(key);
        let mut out = Transitions::with_capacity(self.rows.obs_dim, self.rows.act_dim, n);
        for _ in 0..n {
            out.push_row_of(&self.rows, rng.gen_range(0..self.rows.len()));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::transitions::StepEnd;

    fn demos(episodes: usize, steps: usize) -> DemoSet {
        let mut set = DemoSet {
            obs_dim: 2,
            act_dim: 1,
            episodes: Vec::new(),
        };
        for e in 0..episodes {
            let mut t = Transitions::new(2, 1);
            for s in 0..steps {
                let id = (e * steps + s) as f32;
                t.push(
                    &[id, 0.0],
                    &[0.5],
                    id,
                    &[id, 1.0],
                    StepEnd::time_limit(s + 1 == steps),
                );
            }
            set.episodes.push(t);
        }
        set
    }

    #[test]
    fn draws_depend_only_on_seed_purpose_and_index() {
        let rows = DemoRows::new(&demos(3, 10), 7).unwrap();
        assert_eq!(rows.all().len(), 30);
        let a = rows.sample(64, DrawPurpose::BatchShare, 5);
        assert_eq!(a, rows.sample(64, DrawPurpose::BatchShare, 5));
        assert_ne!(a, rows.sample(64, DrawPurpose::BatchShare, 6));
        assert_ne!(a, rows.sample(64, DrawPurpose::CloningTerm, 5));
        // Every row comes whole from the table: its reward is its id.
        for (i, r) in a.rewards.iter().enumerate() {
            assert_eq!(a.obs[2 * i], *r);
        }
        let seen: std::collections::BTreeSet<u32> = (0..200)
            .flat_map(|k| rows.sample(30, DrawPurpose::BatchShare, k).rewards)
            .map(|r| r as u32)
            .collect();
        assert_eq!(seen.len(), 30, "uniform draws reach every row");
        assert!(DemoRows::new(&demos(0, 0), 7).is_none());
    }
}
