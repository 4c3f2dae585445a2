//! One environment held by the service: the [`WindFarmEnv`], the seed of its running episode and the
//! reference controller a client may have asked for in that episode.

use std::time::Instant;

use common::proto;

use super::error::EnvServiceError;
use crate::env::controllers::reference::reference_controller;
use crate::env::controllers::{Controller, ControllerKind, EpisodeStart};
use crate::env::{Conditions, WindFarmEnv};

/// An environment and its per-episode extras.
pub struct HostedEnv {
    id: u64,
    env: WindFarmEnv,
    episode_seed: u64,
    controller: Option<Box<dyn Controller>>,
    last_used: Instant,
}

impl std::fmt::Debug for HostedEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HostedEnv")
            .field("id", &self.id)
            .field("progress", &self.env.progress())
            .finish_non_exhaustive()
    }
}

/// What a reset or a step hands back for one environment.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The observation after it.
    pub obs: Vec<f32>,
    /// The reward (0 after a reset).
    pub reward: f64,
    /// Whether the episode reached its length.
    pub truncated: bool,
    /// Powers, yaws and measurements.
    pub info: proto::StepInfo,
}

impl HostedEnv {
    /// Hosts `env` under `id`.
    pub fn new(id: u64, env: WindFarmEnv) -> Self {
        Self {
            id,
            env,
            episode_seed: 0,
            controller: None,
            last_used: Instant::now(),
        }
    }

    /// The environment.
    pub fn env(&self) -> &WindFarmEnv {
        &self.env
    }

    /// When a call last used it.
    pub fn last_used(&self) -> Instant {
        self.last_used
    }

    /// Marks it as used now.
    pub fn touch(&mut self) {
        self.last_used = Instant::now();
    }

    /// Whether a step is allowed now: an episode runs and has steps left.
    pub fn check_can_step(&self) -> Result<(), EnvServiceError> {
        match self.env.progress() {
            None => Err(EnvServiceError::NotInEpisode { env_id: self.id }),
            Some((taken, total)) if taken >= total => Err(EnvServiceError::EpisodeOver {
                env_id: self.id,
                steps: total,
            }),
            Some(_) => Ok(()),
        }
    }

    /// Starts an episode under `conditions`, `seed` driving its noise and its controller.
    pub fn reset(
        &mut self,
        seed: u64,
        conditions: &Conditions,
    ) -> Result<Outcome, EnvServiceError> {
        self.controller = None;
        let obs = self
            .env
            .reset(seed, conditions)
            .map_err(|error| self.simulation_error(&error))?;
        self.episode_seed = seed;
        Ok(Outcome {
            obs,
            reward: 0.0,
            truncated: false,
            info: self.info(),
        })
    }

    /// One step with `action` (checked by the caller).
    pub fn step(&mut self, action: &[f32]) -> Result<Outcome, EnvServiceError> {
        self.check_can_step()?;
        let result = self
            .env
            .step(action)
            .map_err(|error| self.simulation_error(&error))?;
        Ok(Outcome {
            obs: result.obs,
            reward: result.reward,
            truncated: result.truncated,
            info: self.info(),
        })
    }

    /// The action the reference controller `kind` takes now; the controller starts with the
    /// episode on the first call and keeps its state until the next reset (or a call for another
    /// kind, which starts that one).
    pub fn controller_action(
        &mut self,
        kind: ControllerKind,
        action: &mut [f32],
    ) -> Result<(), EnvServiceError> {
        self.check_can_step()?;
        let conditions = self
            .env
            .conditions()
            .expect("checked: in an episode")
            .clone();
        if self.controller.as_ref().map(|c| c.kind()) != Some(kind) {
            let mut controller = reference_controller(
                kind,
                self.env.layout(),
                self.env.turbine(),
                conditions.ws_ms,
                conditions.wd_deg,
            )
            .ok_or_else(|| not_a_reference(kind))?;
            controller
                .begin_episode(&EpisodeStart {
                    config: self.env.config(),
                    layout: self.env.layout(),
                    conditions: &conditions,
                    seed: self.episode_seed,
                })
                .map_err(|error| self.simulation_error(&error))?;
            self.controller = Some(controller);
        }
        let controller = self.controller.as_mut().expect("just set");
        controller.act(&self.env.measurements(), action);
        Ok(())
    }

    /// The wire form of the running episode's conditions.
    pub fn conditions(&self) -> proto::EpisodeConditions {
        let c = self.env.conditions().expect("called in an episode");
        proto::EpisodeConditions {
            ws_ms: c.ws_ms,
            wd_deg: c.wd_deg,
            ti: c.ti,
            r#box: c.box_ref.to_string(),
            initial_yaw_deg: c.initial_yaw_deg.clone(),
            episode_steps: self.env.progress().map_or(0, |(_, total)| total as u32),
        }
    }

    /// The wire form of the latest step's info.
    fn info(&self) -> proto::StepInfo {
        let info = self.env.info().expect("called in an episode");
        let m = self.env.measurements();
        let (step, total) = self.env.progress().expect("called in an episode");
        proto::StepInfo {
            time_s: info.time_s,
            step: step as u32,
            episode_steps: total as u32,
            farm_power_w: info.agent_farm_power_w,
            baseline_power_w: info.baseline_farm_power_w,
            yaw_deg: info.yaw_deg.clone(),
            baseline_yaw_deg: info.baseline_yaw_deg.clone(),
            power_w: info.power_w.clone(),
            ws_ms: m.ws_ms.to_vec(),
            wd_deg: m.wd_deg.to_vec(),
        }
    }

    fn simulation_error(&self, error: &dyn std::error::Error) -> EnvServiceError {
        let mut message = error.to_string();
        let mut cause = error.source();
        while let Some(inner) = cause {
            message.push_str(&format!(": {inner}"));
            cause = inner.source();
        }
        EnvServiceError::Simulation {
            env_id: self.id,
            message,
        }
    }
}

/// The refusal of a controller that is not a reference controller.
pub fn not_a_reference(kind: ControllerKind) -> EnvServiceError {
    EnvServiceError::field(
        "controller",
        format!("{kind} is not a reference controller (greedy, lut or expert)"),
    )
}
