//! The trainer side of the learner: everything that turns data into a policy.
//!
//! * [`sac`]: Soft Actor-Critic (networks, configuration, the update).
//! * [`bc`]: behaviour-cloning pretraining of the policy and the critics.
//! * [`finetune`]: options for the move from the pretrained agent to online SAC (all off by default).
//! * [`replay`]: the replay buffer.
//! * [`checkpoint`]: saving and resuming the learner bit-identically.
//! * [`seeds`]: the run's stable seeds; [`torch_setup`]: libtorch threading and device selection.

pub mod bc;
pub mod checkpoint;
pub mod finetune;
pub mod replay;
pub mod sac;
pub mod seeds;
pub mod torch_setup;
