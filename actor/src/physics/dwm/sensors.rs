//! Turbine sensors of the DWM farm (docs/physics/dwm.md, "Sensors").
//!
//! * Rotor-averaged wind `(u, v, w)_i`: the CGI-7 weighted sum of the wind at the seven rotor
//!   nodes (hub + R (0, ξ, η), not rotated with yaw), the turbine's own wake excluded.
//! * Power `P_i = P_tab(u_i cos γ_i)`, thrust `Ct_i = Ct_tab(u_i cos γ_i) cos²γ_i` (the yaw law of
//!   docs/physics/turbine.md, "Yaw corrections"; `u_i` is the x component, γ the yaw relative to
//!   the mean direction).
//! * Measured wind speed `|(u, v, w)_i|`; measured direction `wd + atan(v_i/u_i)` (the reference's
//!   sign, kept so that observations match).

use crate::physics::turbine::{Turbine, CGI7_NODES};

/// What a turbine senses and produces at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorReading {
    /// Rotor-averaged wind `(u, v, w)` in the flow frame, m/s.
    pub wind_ms: [f64; 3],
    /// Electrical power, W.
    pub power_w: f64,
    /// Thrust coefficient (yawed).
    pub ct: f64,
}

impl RotorReading {
    /// Power and thrust of `turbine` at yaw `yaw_rad` in rotor-averaged wind `wind_ms`.
    pub fn new(turbine: &Turbine, wind_ms: [f64; 3], yaw_rad: f64) -> Self {
        let (power_w, ct) = turbine.yawed_power_ct(wind_ms[0], yaw_rad);
        Self {
            wind_ms,
            power_w,
            ct,
        }
    }

    /// Measured wind speed, the 3-D norm of the rotor-averaged wind, m/s.
    pub fn measured_speed_ms(&self) -> f64 {
        let [u, v, w] = self.wind_ms;
        (u * u + v * v + w * w).sqrt()
    }

    /// Measured wind direction `wd + atan(v/u)` for mean direction `wd_deg`, degrees.
    pub fn measured_direction_deg(&self, wd_deg: f64) -> f64 {
        wd_deg + (self.wind_ms[1] / self.wind_ms[0]).atan().to_degrees()
    }
}

/// The seven CGI-7 node positions of a rotor centred at `hub_m` with radius `radius_m`.
pub fn rotor_nodes_m(hub_m: [f64; 3], radius_m: f64) -> [[f64; 3]; 7] {
    CGI7_NODES.map(|n| {
        [
            hub_m[0],
            hub_m[1] + n.xi * radius_m,
            hub_m[2] + n.eta * radius_m,
        ]
    })
}

/// CGI-7 weighted average of per-node wind vectors.
pub fn rotor_average(node_wind_ms: &[[f64; 3]; 7]) -> [f64; 3] {
    let mut avg = [0.0; 3];
    for (node, wind) in CGI7_NODES.iter().zip(node_wind_ms) {
        for c in 0..3 {
            avg[c] += node.weight * wind[c];
        }
    }
    avg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_wind_averages_to_itself_and_follows_the_yaw_law() {
        let turbine = Turbine::dtu10mw();
        let avg = rotor_average(&[[8.0, 0.5, 0.0]; 7]);
        assert!((avg[0] - 8.0).abs() < 1e-12 && (avg[1] - 0.5).abs() < 1e-12);
        let straight = RotorReading::new(&turbine, [8.0, 0.0, 0.0], 0.0);
        let yawed = RotorReading::new(&turbine, [8.0, 0.0, 0.0], 20f64.to_radians());
        assert!((yawed.power_w / straight.power_w - 0.8416).abs() < 1e-4);
        assert!((yawed.ct - 0.7375).abs() < 1e-3);
    }

    #[test]
    fn measured_direction_uses_the_reference_sign() {
        let r = RotorReading {
            wind_ms: [10.0, 1.0, 0.0],
            power_w: 0.0,
            ct: 0.0,
        };
        assert!(
            (r.measured_direction_deg(270.0) - (270.0 + 0.1f64.atan().to_degrees())).abs() < 1e-12
        );
        assert!((r.measured_speed_ms() - 101f64.sqrt()).abs() < 1e-12);
        let nodes = rotor_nodes_m([0.0, 0.0, 119.0], 89.15);
        assert!((nodes[1][1] - 89.15 * (2.0f64 / 3.0).sqrt()).abs() < 1e-9);
    }
}
