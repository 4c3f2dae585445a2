//! The simplest controllers: hold the yaws (greedy), track a constant yaw vector, or replay a
//! recorded yaw trajectory.

use super::{track_yaws, Controller, ControllerError, ControllerKind, EpisodeStart, Measurements};

/// Action 0 on every turbine: the yaws stay where they are.
#[derive(Debug, Clone, Copy, Default)]
pub struct Greedy;

impl Controller for Greedy {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Greedy
    }

    fn begin_episode(&mut self, _start: &EpisodeStart<'_>) -> Result<(), ControllerError> {
        Ok(())
    }

    fn act(&mut self, _m: &Measurements<'_>, action: &mut [f32]) {
        action.fill(0.0);
    }
}

/// Tracks a fixed yaw vector with the expert mapping.
#[derive(Debug, Clone)]
pub struct ConstantYaw {
    target_deg: Vec<f64>,
    max_step_deg: f64,
}

impl ConstantYaw {
    /// Tracks `target_deg`, one yaw per turbine (a single value applies to every turbine).
    pub fn new(target_deg: Vec<f64>) -> Self {
        Self {
            target_deg,
            max_step_deg: 1.0,
        }
    }
}

impl Controller for ConstantYaw {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Constant
    }

    fn begin_episode(&mut self, start: &EpisodeStart<'_>) -> Result<(), ControllerError> {
        let n = start.layout.len();
        if self.target_deg.len() == 1 {
            self.target_deg = vec![self.target_deg[0]; n];
        }
        if self.target_deg.len() != n {
            return Err(ControllerError::ConstantYawCount {
                got: self.target_deg.len(),
                turbines: n,
            });
        }
        self.max_step_deg = start.config.yaw.max_step_deg;
        Ok(())
    }

    fn act(&mut self, m: &Measurements<'_>, action: &mut [f32]) {
        track_yaws(&self.target_deg, m.yaw_deg, self.max_step_deg, action);
    }
}

/// Replays a recorded yaw trajectory: at step `k` it tracks the yaws recorded after step `k`
/// (the last record is held once the recording ends). The environment applies an action at once,
/// so a recording of the same environment is reproduced to float precision.
#[derive(Debug, Clone)]
pub struct YawReplay {
    yaw_deg: Vec<Vec<f64>>,
    step: usize,
    max_step_deg: f64,
}

impl YawReplay {
    /// Replays `yaw_deg`, one yaw vector per agent step.
    pub fn new(yaw_deg: Vec<Vec<f64>>) -> Self {
        Self {
            yaw_deg,
            step: 0,
            max_step_deg: 1.0,
        }
    }
}

impl Controller for YawReplay {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Replay
    }

    fn begin_episode(&mut self, start: &EpisodeStart<'_>) -> Result<(), ControllerError> {
        let n = start.layout.len();
        if let Some(bad) = self.yaw_deg.iter().position(|row| row.len() != n) {
            return Err(ControllerError::ReplayYawCount {
                step: bad,
                got: self.yaw_deg[bad].len(),
                turbines: n,
            });
        }
        if self.yaw_deg.is_empty() {
            return Err(ControllerError::ReplayEmpty);
        }
        self.step = 0;
        self.max_step_deg = start.config.yaw.max_step_deg;
        Ok(())
    }

    fn act(&mut self, m: &Measurements<'_>, action: &mut [f32]) {
        let target = &self.yaw_deg[self.step.min(self.yaw_deg.len() - 1)];
        track_yaws(target, m.yaw_deg, self.max_step_deg, action);
        self.step += 1;
    }
}
