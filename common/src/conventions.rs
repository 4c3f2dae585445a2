//! Angle and unit conventions, stated once for the whole project.
//!
//! # Wind direction
//! Wind direction `wd` is **meteorological**: the compass direction the wind comes *from*, in degrees,
//! clockwise from north. 270° is wind from the west, blowing towards the east.
//!
//! # Flow frame
//! The simulators work in a flow frame: `x` downstream along the episode's mean wind direction, `y` to
//! the left when looking downstream, `z` up from the ground. Farm coordinates (east, north) are rotated
//! about the farm centre by `θ = wd − 270°`, so for `wd = 270°` the flow frame equals (east, north).
//!
//! # Yaw
//! Yaw `γ` is the rotor's misalignment relative to the episode's fixed mean wind direction; the rotor
//! points towards `wd − γ`. **A positive yaw deflects the wake towards negative `y`** (to the right when
//! looking downstream). The steady-state and the dynamic wake models share this sign, so yaw angles move
//! between them unchanged. Power and thrust depend on yaw only through `cos γ`.
//!
//! # Units
//! SI everywhere: metres, seconds, m/s, watts. Names carry their unit as a suffix (`_m`, `_s`, `_ms` for
//! m/s, `_w`, `_deg`, `_rad`). Angles are degrees at interfaces (configs, CLI, wire, files) and radians
//! inside trigonometry.

/// The wind direction (meteorological, degrees) whose flow frame equals (east, north).
pub const FLOW_FRAME_REFERENCE_WD_DEG: f64 = 270.0;

/// Wraps a meteorological direction into `[0, 360)` degrees.
pub fn wrap_direction_deg(wd_deg: f64) -> f64 {
    wd_deg.rem_euclid(360.0)
}

/// The rotation angle `θ = wd − 270°` (radians) that takes farm (east, north) coordinates into the
/// flow frame of wind direction `wd_deg`.
pub fn flow_frame_rotation_rad(wd_deg: f64) -> f64 {
    (wd_deg - FLOW_FRAME_REFERENCE_WD_DEG).to_radians()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_keeps_directions_in_one_turn() {
        assert_eq!(wrap_direction_deg(370.0), 10.0);
        assert_eq!(wrap_direction_deg(-5.0), 355.0);
        assert_eq!(wrap_direction_deg(0.0), 0.0);
    }

    #[test]
    fn west_wind_needs_no_rotation() {
        assert_eq!(flow_frame_rotation_rad(270.0), 0.0);
        assert!((flow_frame_rotation_rad(360.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
