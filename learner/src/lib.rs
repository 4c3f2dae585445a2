//! The learner: the training service that actors and external simulators feed.
//!
//! * [`server`]: the `windfarm.v1.Learner` gRPC service and its graceful shutdown.
//! * [`counters`]: the run's progress counters reported by `Status`.
//! * [`torch_setup`]: libtorch threading and device selection.

pub mod counters;
pub mod server;
pub mod torch_setup;
