//! The expert (docs/environment.md, "Controllers"; docs/physics/serial-refine.md): with perfect
//! knowledge of `(U, wd, TI)` it computes the Serial-Refine yaws `γ*` once per episode and steers
//! towards them with `a_i = clip((γ*_i − γ_i)/γ_max, −1, 1)`.

use std::sync::Arc;

use super::{
    track_yaws, Controller, ControllerError, ControllerKind, EpisodeStart, Measurements,
    YawSetpoints,
};
use crate::physics::layout::Layout;
use crate::physics::optimize;
use crate::physics::turbine::Turbine;

/// Serial-Refine (docs/physics/serial-refine.md, "Project Serial-Refine (default)") on the
/// steady-state model (docs/physics/steady-wake.md) for one farm: the expert's optimiser.
#[derive(Debug, Clone)]
pub struct SerialRefineSetpoints {
    /// Steady-state model and optimiser settings.
    pub expert: optimize::SteadyExpert,
    /// The farm.
    pub layout: Layout,
    /// Its turbine.
    pub turbine: Turbine,
}

impl YawSetpoints for SerialRefineSetpoints {
    fn yaws_deg(&self, ws_ms: f64, wd_deg: f64, ti: f64) -> Vec<f64> {
        self.expert
            .optimal_yaws_deg(&self.layout, &self.turbine, ws_ms, wd_deg, ti)
    }
}

/// The demonstrator: optimal yaws for the true inflow.
#[derive(Clone)]
pub struct ExpertController {
    setpoints: Arc<dyn YawSetpoints>,
    target_deg: Vec<f64>,
    max_step_deg: f64,
}

impl std::fmt::Debug for ExpertController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExpertController")
            .field("target_deg", &self.target_deg)
            .finish_non_exhaustive()
    }
}

impl ExpertController {
    /// An expert whose optimiser is `setpoints` (Serial-Refine on the steady-state model).
    pub fn new(setpoints: Arc<dyn YawSetpoints>) -> Self {
        Self {
            setpoints,
            target_deg: Vec::new(),
            max_step_deg: 1.0,
        }
    }

    /// The yaws of the current episode, degrees (empty before the first episode).
    pub fn target_deg(&self) -> &[f64] {
        &self.target_deg
    }
}

impl Controller for ExpertController {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Expert
    }

    fn begin_episode(&mut self, start: &EpisodeStart<'_>) -> Result<(), ControllerError> {
        let c = start.conditions;
        self.target_deg = self.setpoints.yaws_deg(c.ws_ms, c.wd_deg, c.ti);
        if self.target_deg.len() != start.layout.len() {
            return Err(ControllerError::ExpertYawCount {
                got: self.target_deg.len(),
                turbines: start.layout.len(),
            });
        }
        self.max_step_deg = start.config.yaw.max_step_deg;
        Ok(())
    }

    fn act(&mut self, m: &Measurements<'_>, action: &mut [f32]) {
        track_yaws(&self.target_deg, m.yaw_deg, self.max_step_deg, action);
    }
}
