//! The physics of the farm, free of any runtime: every module here is plain computation.
//!
//! * [`turbine`]: the DTU 10 MW power and thrust curves and the yawed-rotor corrections.
//! * [`layout`]: turbine positions and the flow frame.
//! * [`steady`]: the steady-state Gaussian wake model (deficit, deflection, added turbulence).
//! * [`optimize`]: Serial-Refine yaw optimisation on the steady model (the expert).
//! * [`lut`]: the yaw look-up table built from the optimiser.
//! * [`turbulence`]: Mann turbulence boxes (generation, library, files).
//! * [`dwm`]: the dynamic wake meandering farm simulation.
//! * [`progress`]: the observer that long computations report their progress to.
//!
//! Nothing here depends on tokio, tonic or a progress-bar crate (a test checks it); long work
//! reports progress through a callback.

pub mod dwm;
pub mod layout;
pub mod lut;
pub mod optimize;
pub mod progress;
pub mod steady;
pub mod turbine;
pub mod turbulence;
