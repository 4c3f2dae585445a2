//! Dynamic wake meandering farm simulation (docs/physics/dwm.md), after the DYNAMIKS particle
//! solver.
//!
//! [`farm::DwmFarm`] steps a farm of particle wakes ([`particles`]) that meander with the filtered
//! ambient flow and drift under their own deficit ([`meandering`]), carry Ainslie deficit profiles
//! marched lazily to their travel distance ([`ainslie`]), and superpose linearly at any point
//! ([`wake_field`], [`added_turbulence`]); rotors sense CGI-7 averages ([`sensors`]). Inflow comes
//! from any [`inflow::InflowField`].

pub mod added_turbulence;
pub mod ainslie;
pub mod config;
pub mod error;
pub mod farm;
pub mod flow_map;
pub mod inflow;
pub mod marching;
pub mod meandering;
pub mod particles;
pub mod sensors;
pub mod setup;
pub mod wake_field;

pub use config::DwmConfig;
pub use error::DwmError;
pub use farm::DwmFarm;
pub use inflow::{InflowField, SweptInflow, UniformInflow, WhiteNoiseField};
