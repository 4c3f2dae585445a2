//! What a controller is shown each step. The environment fills it in
//! ([`crate::env::WindFarmEnv::measurements`]) and the controllers read it; it lives with the
//! controllers' contract so that no controller names the environment.

/// The measured quantities a controller may use, latest env-step values (unscaled).
#[derive(Debug, Clone, Copy)]
pub struct Measurements<'a> {
    /// The current observation.
    pub obs: &'a [f32],
    /// Agent yaws, degrees.
    pub yaw_deg: &'a [f64],
    /// Latest env-step measured wind speed per turbine, m/s.
    pub ws_ms: &'a [f64],
    /// Latest env-step measured wind direction per turbine, degrees.
    pub wd_deg: &'a [f64],
}
