//! One episode with a controller: reset, then act and step until truncation.
//!
//! The summary's gain is the paper's metric for one case: the mean over the episode's steps of the
//! % farm power gain `100 (P_agent/P_base − 1)` versus the baseline farm (docs/environment.md,
//! "Evaluation grid"), from the env-step farm powers; steps where the baseline produces nothing are
//! skipped.

use common::transitions::{StepEnd, Transitions};
use serde::Serialize;

use super::conditions::Conditions;
use super::environment::{StepResult, WindFarmEnv};
use super::error::EnvError;
use crate::env::controllers::{Controller, EpisodeStart};

/// Totals of one episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EpisodeSummary {
    /// Agent steps taken.
    pub steps: usize,
    /// Mean % farm power gain versus the baseline farm.
    pub gain_pct: f64,
    /// Mean agent farm power, W.
    pub mean_agent_power_w: f64,
    /// Mean baseline farm power, W.
    pub mean_baseline_power_w: f64,
    /// Mean reward.
    pub mean_reward: f64,
}

/// Runs one episode of `controller` under `conditions` (`seed` drives the measurement noise and the
/// controller's randomness), calling `on_step(obs, action, step)` after every step with the
/// observation the action was chosen from, the action as the controller produced it (the
/// environment clips it) and what the step returned.
pub fn run_episode(
    env: &mut WindFarmEnv,
    controller: &mut dyn Controller,
    seed: u64,
    conditions: &Conditions,
    on_step: impl FnMut(&[f32], &[f32], &StepResult),
) -> Result<EpisodeSummary, EnvError> {
    let summary = run_episode_until(env, controller, seed, conditions, || false, on_step)?;
    Ok(summary.expect("an episode that is never stopped runs to its end"))
}

/// Like [`run_episode`], but asks `stop` before every step and abandons the episode (`None`) as
/// soon as it answers true.
pub fn run_episode_until(
    env: &mut WindFarmEnv,
    controller: &mut dyn Controller,
    seed: u64,
    conditions: &Conditions,
    stop: impl Fn() -> bool,
    mut on_step: impl FnMut(&[f32], &[f32], &StepResult),
) -> Result<Option<EpisodeSummary>, EnvError> {
    let mut obs = env.reset(seed, conditions)?;
    controller.begin_episode(&EpisodeStart {
        config: env.config(),
        layout: env.layout(),
        conditions,
        seed,
    })?;
    let mut action = vec![0.0f32; env.layout().len()];
    let (mut steps, mut gain_steps) = (0usize, 0usize);
    let (mut gain, mut agent_w, mut base_w, mut reward) = (0.0, 0.0, 0.0, 0.0);
    loop {
        if stop() {
            return Ok(None);
        }
        controller.act(&env.measurements(), &mut action);
        let step = env.step(&action)?;
        on_step(&obs, &action, &step);
        steps += 1;
        let (pa, pb) = (
            step.info.agent_farm_power_w,
            step.info.baseline_farm_power_w,
        );
        if pb > 0.0 {
            gain += 100.0 * (pa / pb - 1.0);
            gain_steps += 1;
        }
        agent_w += pa;
        base_w += pb;
        reward += step.reward;
        if step.truncated {
            break;
        }
        obs = step.obs;
    }
    let n = steps as f64;
    Ok(Some(EpisodeSummary {
        steps,
        gain_pct: gain / gain_steps.max(1) as f64,
        mean_agent_power_w: agent_w / n,
        mean_baseline_power_w: base_w / n,
        mean_reward: reward / n,
    }))
}

/// Appends one step to `rows` as training data: the action clipped to `[-1, 1]` as the environment
/// applied it, the reward, and the time limit as truncation (the environment has no end states).
pub fn record_step(rows: &mut Transitions, obs: &[f32], action: &[f32], step: &StepResult) {
    rows.push(
        obs,
        action,
        step.reward as f32,
        &step.obs,
        StepEnd::time_limit(step.truncated),
    );
    let first = rows.actions.len() - action.len();
    for a in &mut rows.actions[first..] {
        *a = a.clamp(-1.0, 1.0);
    }
}
