//! Yaw controllers behind one trait, for the environment loop and the actors (docs/environment.md,
//! "Controllers").
//!
//! Every controller turns the latest [`Measurements`] ([`measurements`]) into an action in
//! `[−1, 1]^N` (±1 = ±γ_max per step). Those that steer towards target yaws `γ*` use the expert
//! mapping `a_i = clip((γ*_i − γ_i)/γ_max, −1, 1)` ([`track_yaws`]).
//!
//! * [`fixed::Greedy`]: always 0 (hold the yaws).
//! * [`fixed::ConstantYaw`]: track one fixed yaw vector.
//! * [`fixed::YawReplay`]: replay a recorded yaw trajectory (e.g. an evaluation episode's).
//! * [`expert::ExpertController`]: Serial-Refine yaws for the true inflow, computed once per episode.
//! * [`lut::LutController`]: LUT yaws for a Polyak-averaged inflow estimate (ρ = 0.05) from the most
//!   upstream turbine.
//! * [`policy::PolicyController`]: the SAC policy MLP of `common::policy`.
//! * [`labelling::LabellingController`]: the policy acting while the expert labels every step
//!   (DAgger's labelling rollouts).
//! * [`reference`]: greedy, LUT and expert built alike wherever they run (`actor episode`, the
//!   environment service).
//!
//! The controllers sit below the environment: they see it only through [`Measurements`] and
//! [`EpisodeStart`] (config, layout, conditions), never as a `WindFarmEnv`, and their errors are
//! [`ControllerError`]s, which the environment's error wraps.
//!
//! Which controller a value is: [`ControllerKind`] ([`Controller::kind`]), the one name for configs,
//! files and the wire.

pub mod error;
pub mod expert;
pub mod fixed;
pub mod labelling;
pub mod lut;
pub mod measurements;
pub mod policy;
pub mod reference;

use common::env_config::EnvConfig;

use crate::env::conditions::Conditions;
use crate::physics::layout::Layout;

pub use common::controller::ControllerKind;
pub use error::ControllerError;
pub use expert::{ExpertController, SerialRefineSetpoints};
pub use fixed::{ConstantYaw, Greedy, YawReplay};
pub use labelling::LabellingController;
pub use lut::LutController;
pub use measurements::Measurements;
pub use policy::PolicyController;

/// What a controller learns at the start of an episode.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeStart<'a> {
    /// The environment config (yaw limits, step size).
    pub config: &'a EnvConfig,
    /// The farm layout (east, north).
    pub layout: &'a Layout,
    /// The true conditions; only the expert may use them.
    pub conditions: &'a Conditions,
    /// A per-episode seed for stochastic controllers.
    pub seed: u64,
}

/// A yaw controller.
pub trait Controller: Send {
    /// Which controller this is (its name goes into logs and files).
    fn kind(&self) -> ControllerKind;

    /// Prepares for a new episode.
    fn begin_episode(&mut self, start: &EpisodeStart<'_>) -> Result<(), ControllerError>;

    /// Writes the action for the current measurements into `action` (one value per turbine).
    fn act(&mut self, measurements: &Measurements<'_>, action: &mut [f32]);
}

/// A source of optimal yaw set-points for a known inflow (Serial-Refine, or a look-up table).
pub trait YawSetpoints: Send + Sync {
    /// Optimal yaw of every turbine for free-stream `ws_ms`, direction `wd_deg` and `ti`, degrees.
    fn yaws_deg(&self, ws_ms: f64, wd_deg: f64, ti: f64) -> Vec<f64>;
}

/// The expert action mapping `a_i = clip((γ*_i − γ_i)/γ_max, −1, 1)`.
pub fn track_yaws(target_deg: &[f64], yaw_deg: &[f64], max_step_deg: f64, action: &mut [f32]) {
    for ((a, target), yaw) in action.iter_mut().zip(target_deg).zip(yaw_deg) {
        *a = ((target - yaw) / max_step_deg).clamp(-1.0, 1.0) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expert_mapping_scales_and_clips() {
        let mut a = [9.0f32; 4];
        track_yaws(&[20.0, 0.0, -3.0, 1.0], &[0.0, 0.0, 0.0, 3.5], 5.0, &mut a);
        assert_eq!(a, [1.0, 0.0, -0.6, -0.5]);
    }
}
