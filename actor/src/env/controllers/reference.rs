//! The reference controllers by name, built the same way wherever they run (`actor episode`, the
//! environment service): `greedy` holds the yaws, `expert` tracks the Serial-Refine yaws of the true
//! inflow, `lut` tracks a look-up table built around the episode's wind speed and direction
//! ([`local_lut`]), fed a Polyak-averaged inflow estimate.

use std::sync::Arc;

use super::{lut, Controller, Expert, Greedy, LutController, SerialRefineSetpoints};
use crate::env::WindFarmEnv;
use crate::physics::lut::{Axis, LutGrid, YawLut};
use crate::physics::optimize;

/// A reference controller that needs nothing but the environment and the case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceController {
    /// Hold the yaws (action 0).
    Greedy,
    /// The yaw look-up table of [`local_lut`].
    Lut,
    /// Serial-Refine yaws for the true inflow.
    Expert,
}

impl std::str::FromStr for ReferenceController {
    type Err = String;

    /// Parses `greedy`, `lut` or `expert`.
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "greedy" => Ok(Self::Greedy),
            "lut" => Ok(Self::Lut),
            "expert" => Ok(Self::Expert),
            _ => Err(format!(
                "controller `{text}`: expected greedy, lut or expert"
            )),
        }
    }
}

impl ReferenceController {
    /// The controller for `env`; the LUT is built around `(ws_ms, wd_deg)` (tens of milliseconds).
    pub fn build(self, env: &WindFarmEnv, ws_ms: f64, wd_deg: f64) -> Box<dyn Controller> {
        match self {
            Self::Greedy => Box::new(Greedy),
            Self::Expert => Box::new(Expert::new(Arc::new(SerialRefineSetpoints {
                expert: optimize::Expert::default(),
                layout: env.layout().clone(),
                turbine: env.turbine().clone(),
            }))),
            Self::Lut => {
                let table = local_lut(env, ws_ms, wd_deg);
                let ti = table.grid.ti;
                Box::new(LutController::new(Arc::new(table), lut::DEFAULT_RHO, ti))
            }
        }
    }
}

/// A look-up table around `(ws, wd)`: speeds ±3 m/s (within 4–25), directions ±15°, 1 m/s and 1°
/// steps, TI 0.05.
pub fn local_lut(env: &WindFarmEnv, ws_ms: f64, wd_deg: f64) -> YawLut {
    let ws_start = (ws_ms.floor() - 3.0).max(4.0);
    let grid = LutGrid {
        ws_ms: Axis {
            start: ws_start,
            step: 1.0,
            count: ((ws_ms.ceil() + 3.0).min(25.0) - ws_start) as usize + 1,
        },
        wd_deg: Axis {
            start: wd_deg.floor() - 15.0,
            step: 1.0,
            count: 31,
        },
        ti: 0.05,
    };
    let expert = optimize::Expert::default();
    YawLut::build(grid, env.layout(), env.turbine(), &expert, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_unknown_ones_are_refused() {
        assert_eq!("lut".parse(), Ok(ReferenceController::Lut));
        assert_eq!("expert".parse(), Ok(ReferenceController::Expert));
        assert_eq!("greedy".parse(), Ok(ReferenceController::Greedy));
        let error = "policy".parse::<ReferenceController>().unwrap_err();
        assert!(error.contains("`policy`"), "{error}");
    }
}
