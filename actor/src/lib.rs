//! The actor side of the system: wind-farm physics and the worker that feeds the learner.
//!
//! Modules are named after the concepts of `physics.md`. The crate never links libtorch; policy
//! inference uses the plain-Rust MLP of `common`.

pub mod cli;
pub mod controllers;
pub mod dwm;
pub mod env;
pub mod layout;
pub mod lut;
pub mod numeric_csv;
pub mod optimize;
pub mod steady;
pub mod turbine;
pub mod turbulence;
pub mod worker;
