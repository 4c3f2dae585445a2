//! The PyWake look-up-table controller (docs/physics/lut.md, "The LUT controller").
//!
//! Each agent step it picks the most upstream turbine by flow-frame `x` at the current direction
//! estimate (ties, within 1 mm, go to the lowest index), updates the inflow estimate from that
//! turbine's latest measured ws and wd with Polyak averaging `x̂ ← (1 − ρ) x̂ + ρ x` (`ρ = 0.05`;
//! the first step initialises `x̂` with the measurement, choosing the turbine at the farm-mean
//! measured direction), looks up `γ*(ŵs, ŵd)` and steers towards it with the expert mapping.

use std::sync::Arc;

use super::{
    track_yaws, Controller, ControllerError, ControllerKind, EpisodeStart, Measurements,
    YawSetpoints,
};
use crate::physics::layout::Layout;
use crate::physics::lut::YawLut;

/// The reference Polyak coefficient ρ.
pub const DEFAULT_RHO: f64 = 0.05;

/// Ties in flow-frame x closer than this count as equal, m.
const TIE_M: f64 = 1e-3;

/// LUT yaws for an estimated inflow.
#[derive(Clone)]
pub struct LutController {
    table: Arc<dyn YawSetpoints>,
    rho: f64,
    ti: f64,
    layout: Option<Layout>,
    max_step_deg: f64,
    estimate: Option<(f64, f64)>,
    target_deg: Vec<f64>,
}

impl std::fmt::Debug for LutController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LutController")
            .field("rho", &self.rho)
            .field("estimate", &self.estimate)
            .finish_non_exhaustive()
    }
}

impl LutController {
    /// A controller looking up `table` (at the table's TI `ti`) with Polyak coefficient `rho`.
    pub fn new(table: Arc<dyn YawSetpoints>, rho: f64, ti: f64) -> Self {
        Self {
            table,
            rho,
            ti,
            layout: None,
            max_step_deg: 1.0,
            estimate: None,
            target_deg: Vec::new(),
        }
    }

    /// The current inflow estimate `(ŵs m/s, ŵd degrees)`, once the first step was seen.
    pub fn estimate(&self) -> Option<(f64, f64)> {
        self.estimate
    }

    /// The latest looked-up yaws, degrees.
    pub fn target_deg(&self) -> &[f64] {
        &self.target_deg
    }
}

impl YawSetpoints for YawLut {
    /// Bilinear lookup; the table's own TI applies, `ti` is ignored.
    fn yaws_deg(&self, ws_ms: f64, wd_deg: f64, _ti: f64) -> Vec<f64> {
        self.yaw_deg(ws_ms, wd_deg)
    }
}

/// The most upstream turbine for direction `wd_deg`: smallest flow-frame x, ties → lowest index.
pub fn most_upstream(layout: &Layout, wd_deg: f64) -> usize {
    let (x, _) = layout.flow_frame_m(wd_deg);
    let mut best = 0;
    for (i, &xi) in x.iter().enumerate().skip(1) {
        if xi < x[best] - TIE_M {
            best = i;
        }
    }
    best
}

impl Controller for LutController {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Lut
    }

    fn begin_episode(&mut self, start: &EpisodeStart<'_>) -> Result<(), ControllerError> {
        self.layout = Some(start.layout.clone());
        self.max_step_deg = start.config.yaw.max_step_deg;
        self.estimate = None;
        self.target_deg.clear();
        Ok(())
    }

    fn act(&mut self, m: &Measurements<'_>, action: &mut [f32]) {
        let layout = self.layout.as_ref().expect("begin_episode before act");
        let direction = self.estimate.map_or_else(
            || m.wd_deg.iter().sum::<f64>() / m.wd_deg.len() as f64,
            |(_, wd)| wd,
        );
        let up = most_upstream(layout, direction);
        let (ws, wd) = (m.ws_ms[up], m.wd_deg[up]);
        let rho = self.rho;
        let next = self.estimate.map_or((ws, wd), |(ws_hat, wd_hat)| {
            (
                (1.0 - rho) * ws_hat + rho * ws,
                (1.0 - rho) * wd_hat + rho * wd,
            )
        });
        self.estimate = Some(next);
        self.target_deg = self.table.yaws_deg(next.0, next.1, self.ti);
        track_yaws(&self.target_deg, m.yaw_deg, self.max_step_deg, action);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{BoxRef, Conditions, EpisodeLength};
    use common::env_config::EnvConfig;

    /// Yaws `[ws, wd − 270, 0, 0]`: the lookup shows which estimate was used.
    struct Echo;

    impl YawSetpoints for Echo {
        fn yaws_deg(&self, ws_ms: f64, wd_deg: f64, _ti: f64) -> Vec<f64> {
            vec![ws_ms, wd_deg - 270.0, 0.0, 0.0]
        }
    }

    #[test]
    fn polyak_estimate_starts_at_the_first_measurement_of_the_upstream_turbine() {
        let (config, layout) = (EnvConfig::default(), Layout::paper_2x2(178.3));
        let conditions = Conditions {
            ws_ms: 10.0,
            wd_deg: 276.0,
            ti: 0.05,
            box_ref: BoxRef::Uniform,
            initial_yaw_deg: vec![0.0; 4],
            length: EpisodeLength::Seconds(60.0),
        };
        let mut lut = LutController::new(Arc::new(Echo), DEFAULT_RHO, 0.05);
        let start = EpisodeStart {
            config: &config,
            layout: &layout,
            conditions: &conditions,
            seed: 0,
        };
        lut.begin_episode(&start).unwrap();
        let mut action = [0.0f32; 4];
        let yaw = [0.0; 4];
        // Turbine 2 (north-west) is upstream at 276°; the others carry decoys.
        let m = |ws: [f64; 4], wd: [f64; 4]| (ws, wd);
        let (ws, wd) = m([1.0, 2.0, 9.0, 4.0], [276.0, 276.0, 276.0, 276.0]);
        fn measure<'a>(yaw: &'a [f64], ws: &'a [f64], wd: &'a [f64]) -> Measurements<'a> {
            Measurements {
                obs: &[],
                yaw_deg: yaw,
                ws_ms: ws,
                wd_deg: wd,
            }
        }
        lut.act(&measure(&yaw, &ws, &wd), &mut action);
        assert_eq!(lut.estimate(), Some((9.0, 276.0)));
        assert_eq!(lut.target_deg(), [9.0, 6.0, 0.0, 0.0]);
        assert_eq!(action, [1.0, 1.0, 0.0, 0.0]);
        let (ws, wd) = m([1.0, 2.0, 11.0, 4.0], [270.0, 270.0, 280.0, 270.0]);
        for k in 1..=30 {
            lut.act(&measure(&yaw, &ws, &wd), &mut action);
            let (ws_hat, wd_hat) = lut.estimate().unwrap();
            let decay = (1.0 - DEFAULT_RHO).powi(k);
            assert!((ws_hat - (11.0 - 2.0 * decay)).abs() < 1e-9);
            assert!((wd_hat - (280.0 - 4.0 * decay)).abs() < 1e-9);
        }
    }

    #[test]
    fn upstream_choice_follows_direction_and_breaks_ties_low() {
        let layout = Layout::paper_2x2(178.3);
        assert_eq!(most_upstream(&layout, 270.0), 0);
        assert_eq!(most_upstream(&layout, 275.0), 2);
        assert_eq!(most_upstream(&layout, 265.0), 0);
        assert_eq!(most_upstream(&layout, 90.0), 1);
    }
}
