//! The expert controller's core: optimal yaws for a known `(U, wd, TI)`
//! (docs/physics/serial-refine.md, "Tie-break and ordering"; docs/environment.md, "Controllers").
//!
//! Exact alignments make the optimum ambiguous (a wake can be steered either way), so the
//! optimiser works at `wd + 0.001°`: that direction orders the turbines upstream first (by the
//! rotated coordinate `x cos ψ + y sin ψ`, `ψ = (270° − wd) mod 360°`, which is the flow-frame `x`)
//! and is used for every farm evaluation of the optimisation. The gain reported by
//! [`SteadyExpert::solve`] re-evaluates both farm powers at the nominal `wd`:
//! `gain = P_farm(γ*)/P_farm(0) − 1`.

use super::Optimizer;
use crate::physics::layout::Layout;
use crate::physics::steady::{DeficitModel, SteadyInflow};
use crate::physics::turbine::Turbine;

/// The shift of the wind direction that breaks exact-alignment ties, degrees.
pub const TIE_BREAK_DEG: f64 = 0.001;

/// The expert's optimiser: a steady-state wake model and a yaw search; it knows the inflow exactly.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SteadyExpert {
    /// The wake deficit model (default Blondel–Cathelain 2020).
    pub deficit: DeficitModel,
    /// The yaw optimiser (default Serial-Refine, 8 × 9).
    pub optimizer: Optimizer,
}

/// Optimal yaws and the farm powers they give, at the nominal wind direction.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpertSolution {
    /// Optimal yaw of each turbine (index order), degrees.
    pub yaw_deg: Vec<f64>,
    /// Farm power at the optimal yaws, W.
    pub farm_power_w: f64,
    /// Farm power at zero yaw, W.
    pub greedy_farm_power_w: f64,
    /// `100 (farm_power_w / greedy_farm_power_w − 1)`.
    pub gain_pct: f64,
}

impl SteadyExpert {
    /// Optimal yaws (degrees, one per turbine of `layout`) for the inflow `(ws_ms, wd_deg, ti)`.
    pub fn optimal_yaws_deg(
        &self,
        layout: &Layout,
        turbine: &Turbine,
        ws_ms: f64,
        wd_deg: f64,
        ti: f64,
    ) -> Vec<f64> {
        let shifted = SteadyInflow {
            ws_ms,
            wd_deg: wd_deg + TIE_BREAK_DEG,
            ti,
        };
        let mut farm = self.deficit.farm(turbine, layout, shifted);
        let order = farm.upstream_order().to_vec();
        self.optimizer
            .optimise(&order, |yaw_deg| farm.farm_power_w(yaw_deg))
    }

    /// Optimal yaws and the farm powers at zero and optimal yaw, evaluated at the nominal `inflow`.
    pub fn solve(
        &self,
        layout: &Layout,
        turbine: &Turbine,
        inflow: SteadyInflow,
    ) -> ExpertSolution {
        let yaw_deg =
            self.optimal_yaws_deg(layout, turbine, inflow.ws_ms, inflow.wd_deg, inflow.ti);
        let mut farm = self.deficit.farm(turbine, layout, inflow);
        let farm_power_w = farm.farm_power_w(&yaw_deg);
        let greedy_farm_power_w = farm.farm_power_w(&vec![0.0; layout.len()]);
        ExpertSolution {
            yaw_deg,
            farm_power_w,
            greedy_farm_power_w,
            gain_pct: 100.0 * (farm_power_w / greedy_farm_power_w - 1.0),
        }
    }
}

/// Optimal yaws (degrees) with the default expert: Blondel deficit, Serial-Refine 8 × 9.
pub fn optimal_yaws_deg(
    layout: &Layout,
    turbine: &Turbine,
    ws_ms: f64,
    wd_deg: f64,
    ti: f64,
) -> Vec<f64> {
    SteadyExpert::default().optimal_yaws_deg(layout, turbine, ws_ms, wd_deg, ti)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/physics/serial-refine.md, "Reference figures": (U, wd) → (upstream yaw, gain %),
    /// downstream yaw 0.
    const CASES: [(f64, f64, f64, f64); 6] = [
        (10.0, 270.0, 20.45, 4.85),
        (8.0, 270.0, 22.15, 11.26),
        (12.0, 270.0, 23.55, 6.27),
        (13.0, 270.0, 22.62, 2.08),
        (10.0, 275.0, 16.88, 33.47),
        (10.0, 265.0, -16.88, 33.47),
    ];

    fn check(
        solution: &ExpertSolution,
        upstream: &[usize],
        downstream: &[usize],
        yaw: f64,
        gain: f64,
        case: (f64, f64),
    ) {
        for &t in upstream {
            assert!(
                (solution.yaw_deg[t] - yaw).abs() < 0.1,
                "{case:?}: {:?}",
                solution.yaw_deg
            );
        }
        for &t in downstream {
            assert!(
                solution.yaw_deg[t].abs() < 0.1,
                "{case:?}: {:?}",
                solution.yaw_deg
            );
        }
        assert!(
            (solution.gain_pct - gain).abs() / gain < 1e-3 + 0.005 / gain,
            "{case:?}: gain {}",
            solution.gain_pct
        );
    }

    #[test]
    fn two_turbines_reference_yaws_and_gains() {
        let turbine = Turbine::dtu10mw();
        let layout = Layout::grid(2, 1, 5.0, 5.0, turbine.diameter_m).unwrap();
        for (ws_ms, wd_deg, yaw, gain) in CASES {
            let inflow = SteadyInflow {
                ws_ms,
                wd_deg,
                ti: 0.05,
            };
            let solution = SteadyExpert::default().solve(&layout, &turbine, inflow);
            check(&solution, &[0], &[1], yaw, gain, (ws_ms, wd_deg));
        }
    }

    #[test]
    fn paper_farm_gives_the_same_rows_and_gain() {
        let turbine = Turbine::dtu10mw();
        let layout = Layout::paper_2x2(turbine.diameter_m);
        for (ws_ms, wd_deg, yaw, gain) in CASES {
            let inflow = SteadyInflow {
                ws_ms,
                wd_deg,
                ti: 0.05,
            };
            let solution = SteadyExpert::default().solve(&layout, &turbine, inflow);
            check(&solution, &[0, 2], &[1, 3], yaw, gain, (ws_ms, wd_deg));
        }
    }

    #[test]
    fn optimiser_ratio_at_the_shifted_direction_matches_the_reference() {
        let turbine = Turbine::dtu10mw();
        let layout = Layout::grid(2, 1, 5.0, 5.0, turbine.diameter_m).unwrap();
        for (wd_deg, expected_pct) in [(270.0, 4.865), (275.0, 33.460), (265.0, 33.473)] {
            let yaw_deg = optimal_yaws_deg(&layout, &turbine, 10.0, wd_deg, 0.05);
            let shifted = SteadyInflow {
                ws_ms: 10.0,
                wd_deg: wd_deg + TIE_BREAK_DEG,
                ti: 0.05,
            };
            let mut farm = DeficitModel::Blondel.farm(&turbine, &layout, shifted);
            let ratio_pct =
                100.0 * (farm.farm_power_w(&yaw_deg) / farm.farm_power_w(&[0.0; 2]) - 1.0);
            assert!(
                (ratio_pct - expected_pct).abs() < 1e-3,
                "{wd_deg}: {ratio_pct}"
            );
        }
    }

    #[test]
    fn floris_variant_stays_in_its_bounds_and_gains() {
        let turbine = Turbine::dtu10mw();
        let layout = Layout::paper_2x2(turbine.diameter_m);
        let expert = SteadyExpert {
            optimizer: "floris".parse().unwrap(),
            ..SteadyExpert::default()
        };
        let inflow = SteadyInflow {
            ws_ms: 10.0,
            wd_deg: 270.0,
            ti: 0.05,
        };
        let solution = expert.solve(&layout, &turbine, inflow);
        assert!(solution.yaw_deg.iter().all(|&y| (0.0..=25.0).contains(&y)));
        assert!(solution.gain_pct > 4.0, "{solution:?}");
    }
}
