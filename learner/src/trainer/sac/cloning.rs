//! The behaviour-cloning term SAC may add to its policy loss (fine-tuning with demonstrations):
//! what it measures ([`BcLoss`]), its rows and weight ([`BcTerm`]) and the demonstrated actions
//! prepared for the policy's log-density ([`ExpertActions`]).

use common::transitions::Transitions;
use serde::{Deserialize, Serialize};
use tch::Tensor;

/// What the behaviour-cloning term of the policy loss measures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BcLoss {
    /// `−mean log π(a_demo|s_demo)`, the pretraining loss: it also narrows σ towards the
    /// near-deterministic expert, which lowers the policy's entropy.
    #[default]
    LogLikelihood,
    /// `mean Σ_d (tanh μ_d(s_demo) − a_demo,d)²`, on the mean action only (as TD3+BC's term): σ is
    /// left to SAC's own objective.
    MeanSquared,
}

/// `weight · ℓ` over demonstration rows, added to the policy loss: `ℓ = −mean log π(a|s)` or the
/// mean squared error of the mean action ([`BcLoss`]).
#[derive(Debug, Clone, Copy)]
pub struct BcTerm<'a> {
    /// Demonstration rows, the same number for every member, member by member (only `obs` and
    /// `actions` are used).
    pub demos: &'a Transitions,
    /// The term's weight.
    pub weight: f64,
    /// What the term measures.
    pub loss: BcLoss,
    /// Demonstrated actions are clipped this far inside `[-1, 1]` before `atanh`.
    pub action_clip_eps: f64,
    /// Count only the rows where the critics value the demonstrated action above the policy's
    /// own mean action, `min_k Q_k(s, a_demo) > min_k Q_k(s, tanh μ(s))` (the Q-filter of Nair et
    /// al. 2018); the other rows add nothing (the term is the sum over the kept rows over all
    /// rows, so it shrinks as the policy overtakes the demonstrations).
    pub q_filter: bool,
}

/// Given actions in `[-1, 1]` (an expert's), ready for [`PolicyNetwork::log_density`]: clipped into
/// `[−1 + ε, 1 − ε]`, inverted through the squashing and with their log-determinant term.
#[derive(Debug)]
pub struct ExpertActions {
    /// `â = atanh(clip(a))`, `[B, act_dim]`.
    pub pre_squash: Tensor,
    /// `Σ_d log(1 − clip(a)_d²)`, `[B]` (`tanh² â = a²`, so no `tanh` is needed).
    pub log_det: Tensor,
}

impl ExpertActions {
    /// Prepares `actions` (`[B, act_dim]`), clipping them `clip_eps` inside the bounds.
    pub fn new(actions: &Tensor, clip_eps: f64) -> Self {
        let clipped = actions.clamp(-1.0 + clip_eps, 1.0 - clip_eps);
        let log_det = (-clipped.square() + 1.0)
            .log()
            .sum_dim_intlist(-1, false, None);
        Self {
            pre_squash: clipped.atanh(),
            log_det,
        }
    }

    /// The rows `rows` (an index tensor) of both parts.
    pub fn select(&self, rows: &Tensor) -> Self {
        Self {
            pre_squash: self.pre_squash.index_select(0, rows),
            log_det: self.log_det.index_select(0, rows),
        }
    }
}
