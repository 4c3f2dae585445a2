//! What can go wrong when an optimiser is chosen or configured.

/// An optimiser name or setting that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OptimizeError {
    /// A name that is not `serial-refine` or `floris`.
    #[error("unknown optimiser `{0}` (serial-refine, floris)")]
    UnknownOptimizer(String),
    /// FLORIS Serial-Refine settings that cannot run.
    #[error("{0}")]
    FlorisSettings(String),
}
