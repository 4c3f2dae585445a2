//! The learner: the training service that actors and external simulators feed.
//!
//! * [`service`]: the `windfarm.v1.Learner` gRPC handlers and the state they share.
//! * [`server`]: binding, serving and graceful shutdown.
//! * [`tasks`]: work queue, leases and staged transitions; [`registry`]: the actors.
//! * [`rate_limiter`]: updates per inserted transition; [`weights`]: policy broadcast;
//!   [`inference`]: remote `Act`.
//! * [`counters`]: the run's progress counters reported by `Status`; [`seeds`]: stable seeds.
//! * [`torch_setup`]: libtorch threading and device selection.

pub mod counters;
pub mod inference;
pub mod rate_limiter;
pub mod registry;
pub mod seeds;
pub mod server;
pub mod service;
pub mod tasks;
pub mod torch_setup;
pub mod transitions;
pub mod weights;
