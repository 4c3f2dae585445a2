//! The run's phases, in order (paper §2.4–2.5; docs/runtime.md, "Phases"):
//!
//! 1. **Demonstrations**: `schedule.demo_episodes` expert episodes are leased to actors; their
//!    transitions become `runs/<name>/demos/demos.bin`.
//! 2. **Pretraining**: behaviour cloning of the actor and return regression of the critics
//!    (`crate::trainer::bc`), then policy version 1 is broadcast. With no demonstrations the untrained policy
//!    is broadcast as version 1.
//! 3. **Snapshot at step 0**: a checkpoint of the pretrained agent and the evaluation of the
//!    initial policy and, once, of the reference controllers (Greedy and LUT by default).
//!    The fine-tuning options (`[finetune]`, [`finetuning`]) then adjust α and the critics.
//! 4. **Online SAC**: training episodes are generated on demand while the rate limiter allows
//!    ([`collection`]); each committed episode goes into the replay buffer and the learner runs the
//!    updates the schedule allows, broadcasting weights every `broadcast_interval_updates`.
//! 5. **Snapshots** every `snapshot_interval_steps` (or at the listed `snapshot_steps`) and at the end: collection pauses, in-flight
//!    training episodes finish, the learner catches up, saves a checkpoint and runs an evaluation
//!    round (a barrier: no weights change while the round runs, so every case sees the snapshot's
//!    policy).
//!
//! Everything runs on one blocking thread that owns the networks and all work generation. It
//! sleeps only on its event inbox ([`crate::service::state::EventInbox`]): the handlers report what happened,
//! the inbox wakes it at the next lease deadline, and a stop request arrives as an event too.
//!
//! **Stopping** ([`stop`]): a requested stop is noticed between two updates, between two events or
//! between two pretraining epochs; the orchestrator then closes the task board, takes in the
//! episodes committed up to that moment, writes a stop checkpoint and returns
//! [`RunOutcome::Stopped`].

pub mod collection;
mod dispatch;
pub mod evaluation;
mod finetuning;
pub mod progress;
mod stop;
mod training;

use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use common::controller::ControllerKind;
use common::demos::DemoSet;
use common::proto::{task, Phase};
use common::shutdown::Shutdown;

use crate::run::config::RunConfig;
use crate::run::dir::{CsvLog, RunDir};
use crate::run::eval_csv::EvalRow;
use crate::run::metrics_csv::MetricsRow;
use crate::run::pretrain_csv::PretrainRow;
use crate::service::state::{EventInbox, SharedState};
use crate::service::task_board::WorkItem;
use crate::trainer::finetune::FineTuner;
use crate::trainer::replay::ReplayBuffer;
use crate::trainer::sac::Sac;
use collection::Collection;
use evaluation::EvalRound;
use progress::RunProgress;

/// Where a run starts.
pub enum Start {
    /// From the beginning: demonstrations first (those an earlier attempt of the run stored are
    /// used again).
    Fresh,
    /// A run continuing from a checkpoint.
    Checkpoint(Box<(Sac, ReplayBuffer, RunProgress)>),
}

/// How [`Orchestrator::run`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunOutcome {
    /// Every phase is done and actors are told the run is over.
    Finished,
    /// A stop was requested; what could be kept is on disk (see [`stop`]).
    Stopped,
}

/// Why a phase did not run to its end.
#[derive(Debug)]
enum Halt {
    /// A stop was requested.
    Stopped,
    /// Something failed.
    Failed(anyhow::Error),
}

impl<E: Into<anyhow::Error>> From<E> for Halt {
    fn from(error: E) -> Self {
        Halt::Failed(error.into())
    }
}

/// A phase's result: its value, or why it stopped.
type Phased<T> = Result<T, Halt>;

/// The owner of the networks, the replay buffer, the run's artefacts and all work generation.
pub struct Orchestrator {
    config: RunConfig,
    run: RunDir,
    state: Arc<SharedState>,
    inbox: EventInbox,
    shutdown: Shutdown,
    sac: Sac,
    replay: ReplayBuffer,
    progress: RunProgress,
    collection: Collection,
    /// What the online updates train and which rows their batches hold (`[finetune]`).
    finetuner: FineTuner,
    /// `(env_steps, updates)` of the newest checkpoint on disk.
    saved: Option<(u64, u64)>,
    eval_log: CsvLog<EvalRow>,
    metrics_log: CsvLog<MetricsRow>,
    last_progress_line: Instant,
    recent_rewards: std::collections::VecDeque<f64>,
}

/// Training episodes whose mean reward the metrics average.
const RECENT_EPISODES: usize = 20;

impl Orchestrator {
    /// An orchestrator for the run in `run`, fed by `inbox`, stopping when `shutdown` is raised.
    pub fn new(
        config: RunConfig,
        run: RunDir,
        state: Arc<SharedState>,
        inbox: EventInbox,
        start: Start,
        shutdown: Shutdown,
    ) -> anyhow::Result<Self> {
        let dims = state.run.dims;
        let config = config.with_agent_seeds();
        let fresh = || {
            (
                Sac::new(
                    config.sac.clone(),
                    dims.observation_dim,
                    dims.action_dim,
                    tch::Device::Cpu,
                ),
                ReplayBuffer::new(config.replay.clone(), dims.observation_dim, dims.action_dim),
                RunProgress::default(),
            )
        };
        let (saved, (sac, replay, progress)) = match start {
            Start::Fresh => (None, fresh()),
            Start::Checkpoint(parts) => {
                let saved = (parts.2.env_steps, parts.0.updates_done);
                (Some(saved), *parts)
            }
        };
        state
            .counters
            .replay_size
            .store(replay.len() as u64, std::sync::atomic::Ordering::Relaxed);
        // Without demonstrations until the run has them (`phases` sets them once known).
        let finetuner = FineTuner::new(
            config.finetune.resolve(),
            None,
            config.pretrain.policy.action_clip_eps,
        );
        let eval_log = CsvLog::append(&run.csv("eval.csv"))?;
        let metrics_log = CsvLog::append(&run.csv("metrics.csv"))?;
        Ok(Self {
            config,
            run,
            state,
            inbox,
            shutdown,
            sac,
            replay,
            progress,
            collection: Collection::default(),
            finetuner,
            saved,
            eval_log,
            metrics_log,
            last_progress_line: Instant::now(),
            recent_rewards: std::collections::VecDeque::new(),
        })
    }

    /// Runs every remaining phase, or until a stop is requested.
    pub fn run(mut self) -> anyhow::Result<RunOutcome> {
        match self.phases() {
            Ok(()) => Ok(RunOutcome::Finished),
            Err(Halt::Stopped) => self.stop(),
            Err(Halt::Failed(error)) => Err(error),
        }
    }

    fn phases(&mut self) -> Phased<()> {
        if !self.progress.pretrained {
            let demos = self.collect_demonstrations()?;
            self.pretrain(&demos)?;
            self.calibrate_for_finetuning(&demos);
            self.finetuner = self.online_finetuner(Some(&demos));
            self.progress.pretrained = true;
        } else if self.config.finetune.resolve().samples_demos_online() {
            let demos = self.stored_demos()?;
            self.finetuner = self.online_finetuner(demos.as_ref());
        }
        // Version 1 after pretraining; on resume, the restored policy under the next version
        // (the new process has broadcast nothing yet).
        self.publish_policy();
        let step = self.progress.env_steps;
        if self.progress.evaluated_snapshot != Some(step) {
            let at_latest = self.run.latest_checkpoint()? == Some(self.run.checkpoint(step));
            if at_latest && !self.progress.interrupted {
                // Resumed from a snapshot whose evaluation round did not complete.
                self.evaluation_round()?;
                self.progress.save(&self.run.checkpoint(step))?;
            } else if step == 0 && self.config.schedule.evaluate_initial_policy {
                self.snapshot()?;
            }
        }
        let online = (
            Instant::now(),
            self.progress.env_steps,
            self.sac.updates_done,
        );
        self.train_online()?;
        let online_s = online.0.elapsed().as_secs_f64().max(1e-9);
        let env_steps_per_s = (self.progress.env_steps - online.1) as f64 / online_s;
        let updates_per_s = (self.sac.updates_done - online.2) as f64 / online_s;
        if self.progress.evaluated_snapshot != Some(self.progress.env_steps) {
            self.snapshot()?;
        }
        self.state.counters.set_phase(Phase::Finished);
        self.state.finish();
        training::plot_learning_curve(&self.run)?;
        tracing::info!(run = %self.run.root().display(), env_steps = self.progress.env_steps, "run finished");
        let status = self.state.counters.status();
        // One parseable line for scripts and tests.
        println!(
            "run finished: env_steps={} updates={} episodes={} transitions={} tasks_reissued={} batches_rejected={} \
             online_env_steps_per_s={env_steps_per_s:.1} online_updates_per_s={updates_per_s:.1}",
            self.progress.env_steps,
            self.sac.updates_done,
            status.episodes_completed,
            status.transitions_received,
            status.tasks_reissued,
            status.batches_rejected
        );
        self.drain_actors();
        Ok(())
    }

    /// Phase 1: expert episodes from the actors, written as the demonstration set (or the set an
    /// earlier attempt of this run wrote, if it holds enough episodes of the right dimensions).
    fn collect_demonstrations(&mut self) -> Phased<DemoSet> {
        let dims = self.state.run.dims;
        let wanted = self.config.schedule.demo_episodes;
        if let Some(demos) = self.stored_demos()? {
            tracing::info!(episodes = wanted, "reusing the stored demonstrations");
            return Ok(demos);
        }
        let mut demos = DemoSet {
            obs_dim: dims.observation_dim,
            act_dim: dims.action_dim,
            episodes: Vec::new(),
        };
        if wanted == 0 {
            return Ok(demos);
        }
        self.state.counters.set_phase(Phase::Demonstrations);
        tracing::info!(episodes = wanted, "phase: expert demonstrations");
        self.state.enqueue((0..wanted).map(|index| {
            WorkItem::expert(crate::trainer::seeds::expert_episode_seed(
                self.config.seed,
                index,
            ))
        }));
        let started = Instant::now();
        while (demos.episodes.len() as u64) < wanted {
            let Some(episode) = self.next_episode()? else {
                continue;
            };
            if !matches!(episode.task.item.work, task::Work::CollectExpert(_)) {
                tracing::warn!(work = ?episode.task.item.work, "unexpected episode while collecting demonstrations; ignored");
                continue;
            }
            // One whole episode: its end is terminal unless truncated, as the file keeps it.
            let mut transitions = episode.task.transitions;
            transitions.close_episode();
            demos.episodes.push(transitions);
            let done = demos.episodes.len();
            tracing::info!(
                "demonstrations: {done}/{wanted} episodes, {} steps, {:.1} episodes/min",
                demos.steps(),
                done as f64 / started.elapsed().as_secs_f64() * 60.0
            );
        }
        demos
            .write(&self.run.demos())
            .context("writing the demonstrations")?;
        Ok(demos)
    }

    /// Phase 2: BC of the policy and the critics on the demonstrations.
    fn pretrain(&mut self, demos: &DemoSet) -> Phased<()> {
        if demos.episodes.is_empty() {
            tracing::info!("no demonstrations: pretraining skipped");
            return Ok(());
        }
        self.state.counters.set_phase(Phase::Pretraining);
        tracing::info!(
            steps = demos.steps(),
            "phase: behaviour-cloning pretraining"
        );
        let shutdown = self.shutdown.clone();
        let keep_going = move || !shutdown.is_requested();
        let report =
            crate::trainer::bc::pretrain(&mut self.sac, demos, &self.config.pretrain, &keep_going)?;
        // Cut short: nothing of it is kept (the resumed run pretrains again from the demos).
        self.check_stop()?;
        for (name, curve) in [
            ("pretrain_policy.csv", &report.policy.curve),
            ("pretrain_critic.csv", &report.critic.curve),
        ] {
            let mut log = CsvLog::append(&self.run.csv(name))?;
            for (epoch, (train, validation)) in
                curve.train.iter().zip(&curve.validation).enumerate()
            {
                log.row(&PretrainRow {
                    epoch: epoch + 1,
                    train_loss: *train,
                    validation_loss: *validation,
                })?;
            }
        }
        tracing::info!(
            policy_best_epoch = report.policy.curve.best_epoch,
            policy_action_error = report.policy.validation_action_error,
            critic_r2 = report.critic.validation_r2,
            "pretraining done"
        );
        Ok(())
    }

    /// Exports the policy network and broadcasts it as the next policy version.
    fn publish_policy(&mut self) {
        self.progress.policy_version += 1;
        let bytes = common::policy::encode_weights(&self.sac.policy.export());
        self.state
            .weights
            .publish(self.progress.policy_version, self.sac.updates_done, bytes);
    }

    /// Writes a checkpoint of the current state into `checkpoints/step_<env_steps>/` and marks it
    /// as the newest.
    fn save_checkpoint(&mut self) -> anyhow::Result<std::path::PathBuf> {
        let dir = self.run.checkpoint(self.progress.env_steps);
        std::fs::create_dir_all(&dir)?;
        crate::trainer::checkpoint::save(&dir, &self.sac, Some(&self.replay))?;
        self.progress.save(&dir)?;
        self.run.mark_latest(&dir)?;
        self.saved = Some((self.progress.env_steps, self.sac.updates_done));
        tracing::info!(dir = %dir.display(), interrupted = self.progress.interrupted, "checkpoint saved");
        Ok(dir)
    }

    /// Checkpoint, then an evaluation round of the checkpointed policy (published first if the
    /// catch-up updates after the last broadcast changed it).
    fn snapshot(&mut self) -> Phased<()> {
        let published = self.state.weights.current().map(|w| w.learner_step);
        if published != Some(self.sac.updates_done) {
            self.publish_policy();
        }
        self.progress.interrupted = false;
        self.progress.next_snapshot_step =
            Some(self.config.schedule.snapshot_after(self.progress.env_steps));
        let dir = self.save_checkpoint()?;
        self.evaluation_round()?;
        // Record the round in the checkpoint too, so a resumed run does not evaluate it again.
        Ok(self.progress.save(&dir)?)
    }

    /// One evaluation round of the current policy (and the reference controllers, once).
    fn evaluation_round(&mut self) -> Phased<()> {
        self.state.counters.set_phase(Phase::Evaluation);
        let schedule = &self.config.schedule;
        let grid = self.config.env.evaluation.wd_deg.len()
            * self.config.env.evaluation.ws_ms.len()
            * self.config.env.boxes.evaluation;
        let cases = schedule.evaluation_cases.map_or(grid, |n| n.min(grid)) as u32;
        if cases == 0 {
            self.progress.evaluated_snapshot = Some(self.progress.env_steps);
            return Ok(());
        }
        let mut controllers = vec![(ControllerKind::Policy, self.progress.policy_version)];
        if !self.progress.references_evaluated {
            controllers.extend(schedule.reference_controllers.iter().map(|&c| (c, 0)));
        }
        let items = evaluation::round_items(
            &controllers,
            cases,
            self.progress.env_steps,
            self.config.env.boxes.seed,
            schedule.stochastic_evaluation,
        );
        tracing::info!(
            cases,
            controllers = controllers.len(),
            "evaluation round at step {}",
            self.progress.env_steps
        );
        let mut round = EvalRound::new(
            items.len(),
            self.progress.env_steps,
            self.config.env.n_turbines(),
            self.config.env.timing.dt_env_s,
        );
        self.state.enqueue(items);
        while !round.is_complete() {
            let Some(episode) = self.next_episode()? else {
                continue;
            };
            if matches!(episode.task.item.work, task::Work::Evaluate(_)) {
                round.record(&episode.task.item, &episode.report)?;
            } else {
                tracing::warn!(work = ?episode.task.item.work, "unexpected episode during an evaluation round; ignored");
            }
        }
        let gains = round.mean_gains();
        for (controller, gain) in &gains {
            tracing::info!(
                %controller,
                step = self.progress.env_steps,
                "mean evaluation gain {gain:+.2} %"
            );
        }
        self.state.counters.record_evaluation(
            self.progress.env_steps,
            gains.iter().map(|(c, g)| (c.to_string(), *g)),
        );
        round.write(
            &mut self.eval_log,
            &self.run.series(self.progress.env_steps),
        )?;
        self.progress.references_evaluated = true;
        self.progress.evaluated_snapshot = Some(self.progress.env_steps);
        Ok(())
    }
}
