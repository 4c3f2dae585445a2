//! Shared ground between the `learner`, the `actor`s and external simulators.
//!
//! * [`proto`]: the generated gRPC code of the `windfarm.v1` contract (`proto/windfarm/v1/`).
//! * [`conventions`]: the angle and unit conventions every crate uses.
//! * [`policy`]: the SAC actor's forward pass (nalgebra) and its weight file format.
//! * [`env_config`]: the environment configuration (TOML, defaults = the paper).
//! * [`observation`]: the observation layout, names and `[-1, 1]` scaling.
//! * [`demos`]: the demonstration dataset format the environment writes and behaviour cloning reads.
//! * [`fonts`]: the font shipped for figures (DejaVu Sans).
//! * [`csv_rows`]: CSV files as rows of serde structs (headers from the row type, `#` metadata).
//!
//! `common` never depends on libtorch: actors and simulators link it without pulling in tch.

pub mod auth;
pub mod conventions;
pub mod csv_rows;
pub mod demos;
pub mod env_config;
pub mod fonts;
pub mod observation;
pub mod policy;
pub mod seeds;

/// Generated messages and service stubs of the `windfarm.v1` package.
pub mod proto {
    #![allow(missing_docs, clippy::all)]
    tonic::include_proto!("windfarm.v1");
}
