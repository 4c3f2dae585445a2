//! Snapshots: a checkpoint of every agent, then one evaluation round for all of them (phases 3
//! and 5). The reference controllers do not depend on the agent, so a population evaluates them
//! once and writes their rows into every agent's `eval.csv`.

use common::controller::ControllerKind;
use common::proto::{task, Phase};

use super::evaluation::{self, EvalRound};
use super::{Orchestrator, Phased};

impl Orchestrator {
    /// After pretraining or on resume: the step-0 snapshot, or the evaluation round a snapshot
    /// checkpoint still owes (the agents are snapshotted together, so the first agent's state is
    /// every agent's).
    pub(super) fn owed_snapshot(&mut self) -> Phased<()> {
        let agent = &self.agents[0];
        let step = agent.progress.env_steps;
        if agent.progress.evaluated_snapshot == Some(step) {
            return Ok(());
        }
        let at_latest = agent.run.latest_checkpoint()? == Some(agent.run.checkpoint(step));
        if at_latest && !agent.progress.interrupted {
            // Resumed from a snapshot whose evaluation round did not complete.
            self.evaluation_round()?;
            for agent in &self.agents {
                let dir = agent.run.checkpoint(agent.progress.env_steps);
                agent.progress.save(&dir)?;
            }
        } else if step == 0 && agent.config.schedule.evaluate_initial_policy {
            self.snapshot()?;
        }
        Ok(())
    }

    /// Writes a checkpoint of every agent into its `checkpoints/step_<env_steps>/`, then marks
    /// them as the newest (all written before any is marked, so the agents' newest checkpoints
    /// stay together).
    pub(super) fn save_checkpoints(&mut self) -> anyhow::Result<()> {
        let mut dirs = Vec::with_capacity(self.agents.len());
        for (index, agent) in self.agents.iter().enumerate() {
            let dir = agent.run.checkpoint(agent.progress.env_steps);
            std::fs::create_dir_all(&dir)?;
            let member = self.sac.member(index);
            crate::trainer::checkpoint::save(&dir, &member, Some(&agent.replay))?;
            agent.progress.save(&dir)?;
            dirs.push(dir);
        }
        for (agent, dir) in self.agents.iter_mut().zip(&dirs) {
            agent.run.mark_latest(dir)?;
            agent.saved = Some((agent.progress.env_steps, self.sac.updates_done));
            tracing::info!(dir = %dir.display(), interrupted = agent.progress.interrupted, "checkpoint saved");
        }
        Ok(())
    }

    /// Checkpoints, then an evaluation round of the checkpointed policies (published first if the
    /// catch-up updates after the last broadcast changed them).
    pub(super) fn snapshot(&mut self) -> Phased<()> {
        let updates = self.sac.updates_done;
        for index in 0..self.agents.len() {
            let published = self.state.agents[index]
                .weights
                .current()
                .map(|w| w.learner_step);
            if published != Some(updates) {
                self.publish_policy(index);
            }
            let agent = &mut self.agents[index];
            agent.progress.interrupted = false;
            agent.progress.next_snapshot_step = Some(
                agent
                    .config
                    .schedule
                    .snapshot_after(agent.progress.env_steps),
            );
        }
        self.save_checkpoints()?;
        self.evaluation_round()?;
        // Record the round in the checkpoints too, so a resumed run does not evaluate it again.
        for agent in &self.agents {
            agent
                .progress
                .save(&agent.run.checkpoint(agent.progress.env_steps))?;
        }
        Ok(())
    }

    /// One evaluation round of every agent's current policy (and the reference controllers, once).
    pub(super) fn evaluation_round(&mut self) -> Phased<()> {
        self.state.counters.set_phase(Phase::Evaluation);
        let first = &self.agents[0].config;
        let schedule = &first.schedule;
        let grid = first.env.evaluation.wd_deg.len()
            * first.env.evaluation.ws_ms.len()
            * first.env.boxes.evaluation;
        let cases = schedule.evaluation_cases.map_or(grid, |n| n.min(grid)) as u32;
        if cases == 0 {
            for agent in &mut self.agents {
                agent.progress.evaluated_snapshot = Some(agent.progress.env_steps);
            }
            return Ok(());
        }
        let (env_seed, stochastic) = (first.env.boxes.seed, schedule.stochastic_evaluation);
        let (turbines, dt_env_s) = (first.env.n_turbines(), first.env.timing.dt_env_s);
        // The reference controllers each agent still needs (a study's runs but the first have
        // none), each of them run once, for the first agent that needs it.
        let wanted: Vec<Vec<ControllerKind>> = self
            .agents
            .iter()
            .map(|a| match a.progress.references_evaluated {
                true => Vec::new(),
                false => a.config.schedule.reference_controllers.clone(),
            })
            .collect();
        let setting = (env_seed, stochastic);
        let mut items = Vec::new();
        let mut rounds = Vec::with_capacity(self.agents.len());
        let mut references = Vec::new();
        for (agent, own) in self.agents.iter().zip(&wanted) {
            let step = agent.progress.env_steps;
            let mut controllers = vec![(ControllerKind::Policy, agent.progress.policy_version)];
            for &controller in own {
                if !references.contains(&controller) {
                    references.push(controller);
                    controllers.push((controller, 0));
                }
            }
            items.extend(evaluation::round_items(
                &controllers,
                cases,
                step,
                setting,
                agent.tag,
            ));
            let expected = cases as usize * (1 + own.len());
            rounds.push(EvalRound::new(expected, step, turbines, dt_env_s));
        }
        tracing::info!(
            cases,
            agents = self.agents.len(),
            references = references.len(),
            "evaluation round at step {}",
            self.agents[0].progress.env_steps
        );
        self.state.enqueue(items);
        while !rounds.iter().all(EvalRound::is_complete) {
            let Some(episode) = self.next_episode()? else {
                continue;
            };
            let task::Work::Evaluate(evaluate) = &episode.task.item.work else {
                tracing::warn!(work = ?episode.task.item.work, "unexpected episode during an evaluation round; ignored");
                continue;
            };
            let item = &episode.task.item;
            if item.agent.index as usize >= rounds.len() {
                tracing::warn!(
                    agent = item.agent.index,
                    "an evaluation episode of an unknown agent; ignored"
                );
                continue;
            }
            let controller = common::controller::evaluated_controller(evaluate)?;
            if controller == ControllerKind::Policy {
                rounds[item.agent.index as usize].record(item, &episode.report)?;
                continue;
            }
            let needing = rounds.iter_mut().zip(&wanted).zip(&self.agents);
            for ((round, own), agent) in needing {
                if own.contains(&controller) {
                    let at_step = evaluation::at_snapshot(item, agent.progress.env_steps);
                    round.record(&at_step, &episode.report)?;
                }
            }
        }
        let population = self.agents.len() > 1;
        for (agent, round) in self.agents.iter_mut().zip(rounds) {
            let step = agent.progress.env_steps;
            let gains = round.mean_gains();
            for (controller, gain) in &gains {
                tracing::info!(%controller, step, run = agent.config.name, "mean evaluation gain {gain:+.2} %");
            }
            let label = |c: &ControllerKind| match c {
                ControllerKind::Policy if population => format!("{}:{c}", agent.config.name),
                _ => c.to_string(),
            };
            self.state
                .counters
                .record_evaluation(step, gains.iter().map(|(c, g)| (label(c), *g)));
            round.write(&mut agent.eval_log, &agent.run.series(step))?;
            agent.progress.references_evaluated = true;
            agent.progress.evaluated_snapshot = Some(step);
        }
        Ok(())
    }
}
