//! What can go wrong when a DWM farm is set up or drawn.

use std::path::PathBuf;

use crate::physics::turbulence::TurbulenceError;

/// Why a DWM farm, its inflow or its flow map could not be made.
#[derive(Debug, thiserror::Error)]
pub enum DwmError {
    /// A solver setting is out of range.
    #[error("dwm config: {field} {reason}")]
    Config {
        /// The field of [`super::DwmConfig`].
        field: &'static str,
        /// What is wrong with its value.
        reason: String,
    },
    /// The meandering filter cannot be built for this cut-off and time step.
    #[error("{0}")]
    Meandering(String),
    /// An argument of the farm does not fit its inflow or is out of range.
    #[error("dwm farm: {0}")]
    Farm(String),
    /// A turbulence box (ambient or wake-added) could not be made.
    #[error(transparent)]
    Turbulence(#[from] TurbulenceError),
    /// The flow map has no grid points.
    #[error("flow map: empty grid")]
    EmptyFlowMap,
    /// The flow map could not be drawn or written.
    #[error("drawing {}: {reason}", path.display())]
    Drawing {
        /// The picture file.
        path: PathBuf,
        /// The plotting back end's error.
        reason: String,
    },
}
