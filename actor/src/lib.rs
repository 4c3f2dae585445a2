//! The actor side of the system: wind-farm physics, the RL environment and the worker that feeds
//! the learner.
//!
//! The crate is laid out in five rooms, from the bottom up:
//!
//! * [`physics`]: the models: turbine, farm layout, steady-state wake model, Serial-Refine
//!   optimiser, yaw look-up table, Mann turbulence boxes and the DWM farm simulation. Plain
//!   computation: no async runtime, no gRPC, no terminal output (long work reports progress through
//!   a callback). The models are described in `docs/physics/`.
//! * [`env`]: the WindGym-style environment built on the physics (conditions, inflow, observations,
//!   reward) and the controllers that act in it (greedy, constant, expert, LUT, policy).
//! * [`worker`]: the loop that registers with a learner, takes leased tasks, runs episodes and
//!   streams transitions (tokio + tonic live here).
//! * [`env_service`]: the environment over gRPC (`actor serve-env`) for other programs, such as
//!   the `windfarm_gym` Python package.
//! * [`cli`]: the `actor` command line, one module per sub-command.
//!
//! The crate never links libtorch; policy inference uses the plain-Rust MLP of `common`.

pub mod cli;
pub mod env;
pub mod env_service;
pub mod physics;
pub mod worker;
