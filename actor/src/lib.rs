//! The actor side of the system: wind-farm physics, the RL environment and the worker that feeds
//! the learner.
//!
//! The crate is laid out in four rooms, from the bottom up:
//!
//! * [`physics`]: the models: turbine, farm layout, steady-state wake model, Serial-Refine
//!   optimiser, yaw look-up table, Mann turbulence boxes and the DWM farm simulation. Plain
//!   computation: no async runtime, no gRPC, no terminal output (long work reports progress through
//!   a callback). The models are described in `docs/physics/`.
//! * [`env`]: the WindGym-style environment built on the physics (conditions, inflow, observations,
//!   reward) and the controllers that act in it (greedy, constant, expert, LUT, policy).
//! * [`worker`]: the loop that registers with a learner, takes leased tasks, runs episodes and
//!   streams transitions (tokio + tonic live here).
//! * [`cli`]: the `actor` command line, one module per sub-command.
//!
//! The crate never links libtorch; policy inference uses the plain-Rust MLP of `common`.

pub mod cli;
pub mod env;
pub mod physics;
pub mod worker;
