//! The yaw look-up table of the LUT baseline controller (docs/physics/lut.md): optimal yaws
//! `γ*(U, wd)` of the expert (docs/physics/serial-refine.md) on a regular grid at one turbulence
//! intensity, bilinear lookup with periodic wind direction.
//!
//! **Grid.** Default: `U = 4…25 m/s` by 1, `wd = 0…359°` by 1, `TI = 0.05`. When the direction axis
//! covers the whole circle (`count · step = 360°`) lookups wrap across 0°/360°; otherwise, like the
//! speed axis, they clamp to the grid's ends.
//!
//! The table's CSV format is described in [`file`].

use common::csv_rows::CsvError;
use rayon::prelude::*;

use crate::physics::layout::Layout;
use crate::physics::optimize::SteadyExpert;
use crate::physics::progress::Progress;
use crate::physics::turbine::Turbine;

pub mod file;

/// Why a look-up table cannot be read or used.
#[derive(Debug, thiserror::Error)]
pub enum LutError {
    /// The file is unreadable or a row is malformed.
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// The header comments are missing or malformed.
    #[error("{source_name}: header: {reason}")]
    Header {
        /// The file.
        source_name: String,
        /// What is wrong.
        reason: String,
    },
    /// The table does not fit the farm it is used with.
    #[error("look-up table does not match the farm: {0}")]
    Mismatch(String),
    /// An axis or the turbulence intensity of the grid is out of range.
    #[error("{0}")]
    Grid(String),
    /// The table could not be written.
    #[error("{path}: cannot write: {error}")]
    Write {
        /// The file.
        path: String,
        /// The I/O error.
        error: std::io::Error,
    },
}

/// A regular axis `start + k·step`, `k = 0…count−1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// First value.
    pub start: f64,
    /// Spacing (positive).
    pub step: f64,
    /// Number of values (at least 1).
    pub count: usize,
}

impl Axis {
    /// The k-th value.
    pub fn value(&self, k: usize) -> f64 {
        self.start + self.step * k as f64
    }

    /// The last value.
    pub fn end(&self) -> f64 {
        self.value(self.count - 1)
    }

    fn validate(&self, name: &str) -> Result<(), LutError> {
        if self.count == 0 || !self.start.is_finite() || !self.step.is_finite() || self.step <= 0.0
        {
            return Err(LutError::Grid(format!(
                "{name} axis needs a finite start, a positive step and ≥ 1 value"
            )));
        }
        Ok(())
    }

    /// Lower index and weight of the upper neighbour for `v`, clamped to the axis.
    fn clamped(&self, v: f64) -> (usize, usize, f64) {
        if self.count == 1 {
            return (0, 0, 0.0);
        }
        let u = ((v - self.start) / self.step).clamp(0.0, (self.count - 1) as f64);
        let lower = (u.floor() as usize).min(self.count - 2);
        (lower, lower + 1, u - lower as f64)
    }

    /// Like `clamped`, but periodic with period `count·step`.
    fn periodic(&self, v: f64) -> (usize, usize, f64) {
        let u = ((v - self.start) / self.step).rem_euclid(self.count as f64);
        let lower = (u.floor() as usize).min(self.count - 1);
        (lower, (lower + 1) % self.count, u - lower as f64)
    }
}

/// The grid of a look-up table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LutGrid {
    /// Free-stream wind speeds, m/s.
    pub ws_ms: Axis,
    /// Wind directions, degrees.
    pub wd_deg: Axis,
    /// Turbulence intensity of every entry.
    pub ti: f64,
}

impl Default for LutGrid {
    fn default() -> Self {
        Self {
            ws_ms: Axis {
                start: 4.0,
                step: 1.0,
                count: 22,
            },
            wd_deg: Axis {
                start: 0.0,
                step: 1.0,
                count: 360,
            },
            ti: 0.05,
        }
    }
}

impl LutGrid {
    /// Checks the axes and the turbulence intensity.
    pub fn validate(&self) -> Result<(), LutError> {
        self.ws_ms.validate("ws_ms")?;
        self.wd_deg.validate("wd_deg")?;
        if self.ws_ms.start <= 0.0 {
            return Err(LutError::Grid("wind speeds must be positive".into()));
        }
        if !(self.ti > 0.0 && self.ti < 1.0) {
            return Err(LutError::Grid(format!(
                "ti must lie in (0, 1), got {}",
                self.ti
            )));
        }
        Ok(())
    }

    /// Whether the direction axis closes the circle, so that lookups wrap.
    pub fn is_periodic(&self) -> bool {
        (self.wd_deg.step * self.wd_deg.count as f64 - 360.0).abs() < 1e-9
    }

    fn points(&self) -> usize {
        self.ws_ms.count * self.wd_deg.count
    }
}

/// Optimal yaws on a grid of wind speed and direction.
#[derive(Debug, Clone, PartialEq)]
pub struct YawLut {
    /// The grid.
    pub grid: LutGrid,
    /// The farm layout the table was built for.
    pub layout: Layout,
    /// Yaws (degrees), indexed `[(i_ws · n_wd + i_wd) · n_turbines + turbine]`.
    yaw_deg: Vec<f64>,
}

impl YawLut {
    /// Builds the table with `expert` on all cores, reporting one unit of `progress` per grid point.
    pub fn build(
        grid: LutGrid,
        layout: &Layout,
        turbine: &Turbine,
        expert: &SteadyExpert,
        progress: &dyn Progress,
    ) -> Self {
        progress.begin(grid.points() as u64);
        progress.describe("building yaw look-up table");
        let n_wd = grid.wd_deg.count;
        let rows: Vec<Vec<f64>> = (0..grid.points())
            .into_par_iter()
            .map(|index| {
                let ws_ms = grid.ws_ms.value(index / n_wd);
                let wd_deg = grid.wd_deg.value(index % n_wd);
                let yaw = expert.optimal_yaws_deg(layout, turbine, ws_ms, wd_deg, grid.ti);
                progress.advance(1);
                yaw
            })
            .collect();
        Self {
            grid,
            layout: layout.clone(),
            yaw_deg: rows.concat(),
        }
    }

    /// Number of turbines.
    pub fn turbines(&self) -> usize {
        self.layout.len()
    }

    /// The stored yaws of grid point `(i_ws, i_wd)`.
    pub fn at_grid(&self, i_ws: usize, i_wd: usize) -> &[f64] {
        let n = self.turbines();
        let start = (i_ws * self.grid.wd_deg.count + i_wd) * n;
        &self.yaw_deg[start..start + n]
    }

    /// Bilinear lookup of the yaws (degrees) at `(ws_ms, wd_deg)`: exact at grid points, periodic in
    /// direction when the grid closes the circle, clamped to the grid otherwise.
    pub fn yaw_deg(&self, ws_ms: f64, wd_deg: f64) -> Vec<f64> {
        let (s0, s1, ws_weight) = self.grid.ws_ms.clamped(ws_ms);
        let (d0, d1, wd_weight) = if self.grid.is_periodic() {
            self.grid.wd_deg.periodic(wd_deg)
        } else {
            self.grid.wd_deg.clamped(wd_deg)
        };
        let corners = [
            (self.at_grid(s0, d0), (1.0 - ws_weight) * (1.0 - wd_weight)),
            (self.at_grid(s0, d1), (1.0 - ws_weight) * wd_weight),
            (self.at_grid(s1, d0), ws_weight * (1.0 - wd_weight)),
            (self.at_grid(s1, d1), ws_weight * wd_weight),
        ];
        (0..self.turbines())
            .map(|t| corners.iter().map(|(yaw, w)| w * yaw[t]).sum())
            .collect()
    }

    /// Errors unless the table was built for `layout` (same turbines at the same places, to 1 mm).
    pub fn check_layout(&self, layout: &Layout) -> Result<(), LutError> {
        if layout.len() != self.turbines() {
            return Err(LutError::Mismatch(format!(
                "the table has {} turbines, the farm {}",
                self.turbines(),
                layout.len()
            )));
        }
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3);
        if !same(&layout.east_m, &self.layout.east_m)
            || !same(&layout.north_m, &self.layout.north_m)
        {
            return Err(LutError::Mismatch("the turbine positions differ".into()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::progress::Silent;

    /// A small table (3 speeds × 72 directions) for the tests of this module and [`super::file`].
    pub(super) fn small_lut() -> YawLut {
        let turbine = Turbine::dtu10mw();
        let layout = Layout::paper_2x2(turbine.diameter_m);
        let grid = LutGrid {
            ws_ms: Axis {
                start: 9.0,
                step: 1.0,
                count: 3,
            },
            wd_deg: Axis {
                start: 0.0,
                step: 5.0,
                count: 72,
            },
            ti: 0.05,
        };
        YawLut::build(grid, &layout, &turbine, &SteadyExpert::default(), &Silent)
    }

    #[test]
    fn exact_at_grid_points_and_periodic_across_north() {
        let lut = small_lut();
        let turbine = Turbine::dtu10mw();
        let expected =
            crate::physics::optimize::optimal_yaws_deg(&lut.layout, &turbine, 10.0, 270.0, 0.05);
        assert_eq!(lut.yaw_deg(10.0, 270.0), expected);
        assert_eq!(lut.yaw_deg(11.0, 355.0), lut.at_grid(2, 71));
        // Halfway between 355° and 0° (= 360°) is the mean of the two columns.
        let across = lut.yaw_deg(10.0, 357.5);
        let (a, b) = (lut.at_grid(1, 71), lut.at_grid(1, 0));
        for t in 0..4 {
            assert!((across[t] - 0.5 * (a[t] + b[t])).abs() < 1e-12);
        }
        assert_eq!(lut.yaw_deg(10.0, 357.5), lut.yaw_deg(10.0, -2.5));
        assert_eq!(lut.yaw_deg(10.0, 0.0), lut.yaw_deg(10.0, 360.0));
        // Speeds clamp to the grid.
        assert_eq!(lut.yaw_deg(30.0, 270.0), lut.at_grid(2, 54));
    }
}
