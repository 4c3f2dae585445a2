//! The WindGym-equivalent RL environment (docs/environment.md; invariants in its
//! "Reference figures").
//!
//! * [`environment`]: [`WindFarmEnv`] with `reset(seed, conditions)` and `step(action)`: an agent
//!   farm and a baseline farm driven by one inflow instance, reward `P_agent/P_base − 1`.
//! * [`conditions`]: training condition sampling and the evaluation grid with stable case ids.
//! * [`history`]: sub-step averaging and the measurement histories behind observation and reward.
//! * [`inflow_source`]: where an episode's ambient wind comes from.
//! * [`runner`]: one episode with a controller, its time series and its summary.
//! * [`controllers`]: the controllers that act in the environment (greedy, constant, expert, LUT,
//!   policy).
//! * [`plot`]: the episode figure (farm power gain and yaws over time).
//! * [`progress_bar`]: the physics' progress reports shown as terminal progress bars.
//!
//! The modules form a downward chain: [`conditions`], [`history`] and [`progress_bar`] at the
//! bottom; [`controllers`] on them (with their own [`controllers::Measurements`] and
//! [`controllers::ControllerError`], never naming the environment); [`error`] above the
//! controllers (its [`EnvError`] wraps a controller's error); [`inflow_source`] and
//! [`environment`] above that; [`runner`] and [`plot`] on top.
//!
//! ```no_run
//! use std::sync::Arc;
//! use actor::env::{conditions, UniformSource, WindFarmEnv};
//! use actor::physics::dwm::DwmConfig;
//! use common::env_config::EnvConfig;
//! let config = EnvConfig::default();
//! let mut env = WindFarmEnv::new(config.clone(), DwmConfig::default(), Arc::new(UniformSource)).unwrap();
//! let mut case = conditions::sample_training(&config, 1, 0);
//! case.box_ref = conditions::BoxRef::Uniform;
//! let _obs = env.reset(0, &case).unwrap();
//! let step = env.step(&[0.0; 4]).unwrap();
//! println!("reward {}", step.reward);
//! ```

pub mod conditions;
pub mod controllers;
pub mod environment;
pub mod error;
pub mod history;
pub mod inflow_source;
pub mod plot;
pub mod progress_bar;
pub mod runner;

pub use conditions::{BoxRef, Conditions, EpisodeLength, EvalCase};
pub use controllers::Measurements;
pub use environment::{StepInfo, StepResult, WindFarmEnv};
pub use error::EnvError;
pub use inflow_source::{
    EpisodeInflow, InflowSource, LibrarySource, MannSource, UniformSource, WhiteNoiseSource,
};
