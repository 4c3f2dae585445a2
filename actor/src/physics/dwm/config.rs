//! Settings of the DWM farm simulation (docs/physics/dwm.md, "Settings"). The defaults reproduce
//! the reference solver; unknown keys are errors.

use serde::{Deserialize, Serialize};

use super::error::DwmError;
use super::meandering::CutoffRule;
use super::wake_field::CentreInterpolation;

/// DWM solver settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DwmConfig {
    /// Simulation time step, s (docs/physics/dwm.md, "Time step"; default 5).
    pub dt_s: f64,
    /// Ainslie marching step in rotor radii (docs/physics/dwm.md, "Marching"; default 0.1).
    pub march_step_r: f64,
    /// Meandering filter cut-off rule (docs/physics/dwm.md, "Meandering and self-induced drift";
    /// default `quarter_rotor_pass`, f_c = U/(4D)).
    pub cutoff: CutoffRule,
    /// Wake-centre interpolation between particles (docs/physics/dwm.md, "Wind at a point";
    /// default `pchip`).
    pub centre_interpolation: CentreInterpolation,
    /// Whether wake-added turbulence is applied (docs/physics/dwm.md, "Added turbulence";
    /// default true, as in the reference).
    pub added_turbulence: bool,
    /// Maximum yaw rate of the actuator, °/s (docs/physics/turbine.md, "Yaw actuator"; default
    /// 0.5).
    pub yaw_rate_deg_s: f64,
}

impl Default for DwmConfig {
    fn default() -> Self {
        Self {
            dt_s: 5.0,
            march_step_r: 0.1,
            cutoff: CutoffRule::QuarterRotorPass,
            centre_interpolation: CentreInterpolation::Pchip,
            added_turbulence: true,
            yaw_rate_deg_s: crate::physics::turbine::MAX_YAW_RATE_DEG_PER_S,
        }
    }
}

impl DwmConfig {
    /// Checks the settings; the error names the offending field.
    pub fn validate(&self) -> Result<(), DwmError> {
        let positive = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(DwmError::Config {
                    field,
                    reason: format!("must be positive and finite, got {v}"),
                })
            }
        };
        positive("dt_s", self.dt_s)?;
        positive("march_step_r", self.march_step_r)?;
        positive("yaw_rate_deg_s", self.yaw_rate_deg_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_the_reference_and_unknown_keys_fail() {
        let c: DwmConfig = toml::from_str("dt_s = 2.5").unwrap();
        assert_eq!(
            c,
            DwmConfig {
                dt_s: 2.5,
                ..DwmConfig::default()
            }
        );
        assert!(c.added_turbulence);
        assert!(toml::from_str::<DwmConfig>("dts = 2.5").is_err());
        assert!(DwmConfig { dt_s: 0.0, ..c }
            .validate()
            .unwrap_err()
            .to_string()
            .contains("dt_s"));
    }
}
