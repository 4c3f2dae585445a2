//! DAgger's labelling rollout (docs/training.md, "DAgger"): the policy drives the farm while the
//! expert, on the same measurements, says what it would do at every step; with probability β
//! (the expert share) a step takes the expert's action instead of the policy's, as in Ross et
//! al.'s mixture policy. The expert's action of each step is its label, read with
//! [`LabellingController::labels`] while the episode runs.

use std::sync::{Arc, Mutex};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{
    Controller, ControllerError, ControllerKind, EpisodeStart, ExpertController, Measurements,
    PolicyController,
};

/// The expert's action of the latest step, shared with whoever records the episode.
pub type LabelCell = Arc<Mutex<Vec<f32>>>;

/// The policy acting, the expert labelling.
pub struct LabellingController {
    policy: PolicyController,
    expert: ExpertController,
    expert_share: f64,
    label: LabelCell,
    proposal: Vec<f32>,
    rng: ChaCha8Rng,
}

/// Salt of the mixing draws' generator (apart from the policy's noise, seeded by the episode too).
const MIXING_SALT: u64 = 0x4441_6767_6572_0001;

impl LabellingController {
    /// `policy` acts, `expert` labels, and a step takes the expert's action with probability
    /// `expert_share` (in `[0, 1]`).
    pub fn new(policy: PolicyController, expert: ExpertController, expert_share: f64) -> Self {
        Self {
            policy,
            expert,
            expert_share,
            label: Arc::new(Mutex::new(Vec::new())),
            proposal: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }

    /// The cell holding the expert's action of the latest step.
    pub fn labels(&self) -> LabelCell {
        self.label.clone()
    }
}

impl Controller for LabellingController {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Policy
    }

    fn begin_episode(&mut self, start: &EpisodeStart<'_>) -> Result<(), ControllerError> {
        self.policy.begin_episode(start)?;
        self.expert.begin_episode(start)?;
        self.rng = ChaCha8Rng::seed_from_u64(common::seeds::mix64(start.seed ^ MIXING_SALT));
        Ok(())
    }

    fn act(&mut self, m: &Measurements<'_>, action: &mut [f32]) {
        let mut label = self.label.lock().unwrap_or_else(|e| e.into_inner());
        label.resize(action.len(), 0.0);
        self.expert.act(m, &mut label);
        // The policy acts at every step, so that its noise stream does not depend on the draws.
        self.proposal.resize(action.len(), 0.0);
        self.policy.act(m, &mut self.proposal);
        let expert_acts = self.expert_share > 0.0 && self.rng.gen::<f64>() < self.expert_share;
        action.copy_from_slice(if expert_acts { &label } else { &self.proposal });
    }
}
