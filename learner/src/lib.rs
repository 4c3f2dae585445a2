//! The learner: the training service that actors and external simulators feed.
//!
//! * [`server`]: the `windfarm.v1.Learner` gRPC service and its graceful shutdown.
//! * [`counters`]: the run's progress counters reported by `Status`.
//! * [`torch_setup`]: libtorch threading and device selection.
//! * [`sac`]: Soft Actor-Critic (networks, config, update).
//! * [`replay`]: the replay buffer.
//! * [`bc`]: behaviour-cloning pretraining of the actor and the critics.
//! * [`checkpoint`]: saving and resuming the learner bit-identically.
//! * [`bench`]: throughput measurements behind `learner bench`.

pub mod bc;
pub mod bench;
pub mod checkpoint;
pub mod counters;
pub mod replay;
pub mod sac;
pub mod server;
pub mod torch_setup;
