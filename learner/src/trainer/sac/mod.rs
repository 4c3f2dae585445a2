//! Soft Actor-Critic (Haarnoja et al. 2018) as the paper uses it (§2.2), on tch.
//!
//! * [`config`]: every hyper-parameter with its documented default.
//! * [`networks`]: the tanh-squashed Gaussian policy network (the actor of actor-critic) and the
//!   batched twin critics.
//! * [`params`]: the parameter store, P members' tensors in one flat tensor.
//! * [`adam`]: Adam on flat parameter tensors, its state checkpointable.
//! * [`cloning`]: the behaviour-cloning term of the policy loss and the expert actions it uses.
//! * [`update`]: the agent and its gradient update, readable top to bottom; [`population`]: P
//!   agents as one (building, taking a member out, stacking members back).
//!
//! ```no_run
//! use learner::trainer::replay::{ReplayBuffer, ReplayConfig};
//! use learner::trainer::sac::{Sac, SacConfig};
//! let config = SacConfig::default();
//! let mut replay = ReplayBuffer::new(ReplayConfig::default(), 24, 4);
//! let mut sac = Sac::new(config.clone(), 24, 4, tch::Device::Cpu);
//! // ... replay.insert(&transitions) as actors report them, then:
//! if let Some(batch) = replay.sample(config.batch_size) {
//!     let metrics = sac.update(&batch);
//!     println!("losses/critic {}", metrics.critic_loss);
//! }
//! ```

pub mod adam;
pub mod cloning;
pub mod config;
pub mod networks;
pub mod params;
pub mod population;
pub mod update;

pub use cloning::{BcLoss, BcTerm};
pub use config::SacConfig;
pub use update::{Sac, UpdateMetrics, UpdatePlan};
