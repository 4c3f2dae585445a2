//! The learner: the training service that actors and external simulators feed.
//!
//! * [`service`]: the `windfarm.v1.Learner` gRPC handlers and the state they share.
//! * [`server`]: binding, serving and graceful shutdown.
//! * [`tasks`]: work queue, leases and staged transitions; [`registry`]: the actors.
//! * [`rate_limiter`]: updates per inserted transition; [`weights`]: policy broadcast;
//!   [`inference`]: remote `Act`.
//! * [`counters`]: the run's progress counters reported by `Status`; [`seeds`]: stable seeds.
//! * [`torch_setup`]: libtorch threading and device selection.
//! * [`sac`]: Soft Actor-Critic (networks, config, update).
//! * [`replay`]: the replay buffer.
//! * [`bc`]: behaviour-cloning pretraining of the actor and the critics.
//! * [`checkpoint`]: saving and resuming the learner bit-identically.
//! * [`bench`]: throughput measurements behind `learner bench`.

pub mod bc;
pub mod bench;
pub mod bench_runtime;
pub mod checkpoint;
pub mod counters;
pub mod inference;
pub mod local_actors;
pub mod orchestrator;
pub mod plots;
pub mod rate_limiter;
pub mod registry;
pub mod replay;
pub mod run_config;
pub mod run_dir;
pub mod sac;
pub mod seeds;
pub mod server;
pub mod service;
pub mod tasks;
pub mod torch_setup;
pub mod train;
pub mod weights;
