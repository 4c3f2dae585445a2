//! Yaw optimisation on the steady-state model (docs/physics/serial-refine.md) and the expert built
//! on it.
//!
//! * [`serial_refine`]: the project's Serial-Refine ("Project Serial-Refine (default)"), the
//!   default;
//! * [`floris`]: the FLORIS `YawOptimizationSR` variant ("FLORIS variant"), as an option;
//! * [`expert`]: optimal yaws for a known inflow, with the exact-alignment tie-break, and the
//!   resulting gain over zero yaw.

pub mod error;
pub mod expert;
pub mod floris;
pub mod serial_refine;

pub use error::OptimizeError;
pub use expert::{optimal_yaws_deg, ExpertSolution, SteadyExpert};
pub use floris::FlorisSerialRefine;
pub use serial_refine::SerialRefine;

/// The choice of yaw optimiser.
#[derive(Debug, Clone, PartialEq)]
pub enum Optimizer {
    /// Serial-Refine of docs/physics/serial-refine.md, "Project Serial-Refine (default)".
    SerialRefine(SerialRefine),
    /// FLORIS Serial-Refine of docs/physics/serial-refine.md, "FLORIS variant".
    Floris(FlorisSerialRefine),
}

impl Default for Optimizer {
    fn default() -> Self {
        Self::SerialRefine(SerialRefine::default())
    }
}

impl Optimizer {
    /// Optimises the yaws (degrees) of the turbines visited in `order` (upstream first).
    pub fn optimise(&self, order: &[usize], farm_power_w: impl FnMut(&[f64]) -> f64) -> Vec<f64> {
        match self {
            Self::SerialRefine(sr) => sr.optimise(order, farm_power_w),
            Self::Floris(floris) => floris.optimise(order, farm_power_w),
        }
    }
}

impl std::str::FromStr for Optimizer {
    type Err = OptimizeError;
    /// `serial-refine` or `floris`, each with its default settings.
    fn from_str(name: &str) -> Result<Self, OptimizeError> {
        match name {
            "serial-refine" => Ok(Self::default()),
            "floris" => Ok(Self::Floris(FlorisSerialRefine::default())),
            other => Err(OptimizeError::UnknownOptimizer(other.to_string())),
        }
    }
}
