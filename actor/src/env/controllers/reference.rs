//! The reference controllers ([`ControllerKind::REFERENCES`]: greedy, LUT, expert), built the same
//! way wherever they run (`actor episode`, the environment service): `greedy` holds the yaws,
//! `expert` tracks the Serial-Refine yaws of the true inflow, `lut` tracks a look-up table built
//! around the episode's wind speed and direction ([`local_lut`]), fed a Polyak-averaged inflow
//! estimate.

use std::sync::Arc;

use super::{
    lut, Controller, ControllerKind, ExpertController, Greedy, LutController, SerialRefineSetpoints,
};
use crate::physics::layout::Layout;
use crate::physics::lut::{Axis, LutGrid, YawLut};
use crate::physics::optimize;
use crate::physics::turbine::Turbine;

/// The reference controller `kind` for the farm `layout` of `turbine`s (an environment's
/// `layout()` and `turbine()`), the LUT built around `(ws_ms, wd_deg)` (tens of milliseconds);
/// `None` for a controller that needs more than the farm (policy, constant, replay).
pub fn reference_controller(
    kind: ControllerKind,
    layout: &Layout,
    turbine: &Turbine,
    ws_ms: f64,
    wd_deg: f64,
) -> Option<Box<dyn Controller>> {
    Some(match kind {
        ControllerKind::Greedy => Box::new(Greedy),
        ControllerKind::Expert => {
            Box::new(ExpertController::new(Arc::new(SerialRefineSetpoints {
                expert: optimize::SteadyExpert::default(),
                layout: layout.clone(),
                turbine: turbine.clone(),
            })))
        }
        ControllerKind::Lut => {
            let table = local_lut(layout, turbine, ws_ms, wd_deg);
            let ti = table.grid.ti;
            Box::new(LutController::new(Arc::new(table), lut::DEFAULT_RHO, ti))
        }
        ControllerKind::Policy | ControllerKind::Constant | ControllerKind::Replay => return None,
    })
}

/// A look-up table for the farm `layout` of `turbine`s around `(ws, wd)`: speeds ±3 m/s (within
/// 4–25), directions ±15°, 1 m/s and 1° steps, TI 0.05.
pub fn local_lut(layout: &Layout, turbine: &Turbine, ws_ms: f64, wd_deg: f64) -> YawLut {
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
    let expert = optimize::SteadyExpert::default();
    crate::env::progress_bar::build_lut(grid, layout, turbine, &expert)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exactly_the_references_are_built() {
        let turbine = Turbine::dtu10mw();
        let layout = Layout::paper_2x2(turbine.diameter_m);
        for kind in ControllerKind::ALL {
            let built = reference_controller(kind, &layout, &turbine, 10.0, 270.0);
            assert_eq!(
                built.map(|c| c.kind()),
                ControllerKind::REFERENCES.contains(&kind).then_some(kind)
            );
        }
    }
}
