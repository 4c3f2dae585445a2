//! Shared ground between the `learner`, the `actor`s and external simulators.
//!
//! * [`proto`]: the generated gRPC code of the `windfarm.v1` contract (`proto/windfarm/v1/`).
//! * [`conventions`]: the angle and unit conventions every crate uses.
//!
//! `common` never depends on libtorch: actors and simulators link it without pulling in tch.

pub mod conventions;

/// Generated messages and service stubs of the `windfarm.v1` package.
pub mod proto {
    #![allow(missing_docs, clippy::all)]
    tonic::include_proto!("windfarm.v1");
}
