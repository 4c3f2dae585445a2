//! The run's phases, in order (paper §2.4–2.5; docs/runtime.md, "Phases"):
//!
//! 1. **Demonstrations**: `schedule.demo_episodes` expert episodes are leased to actors; their
//!    transitions become `runs/<name>/demos/demos.bin`. A set already there with enough episodes
//!    (an interrupted attempt's) is reused, not collected again.
//! 2. **Pretraining**: behaviour cloning of the policy and return regression of the critics
//!    (`crate::trainer::bc`), then policy version 1 is broadcast. With no demonstrations the untrained policy
//!    is broadcast as version 1.
//! 3. **Snapshot at step 0**: a checkpoint of the pretrained agent and the evaluation of the
//!    initial policy and, once, of the reference controllers (Greedy and LUT by default).
//! 4. **Online SAC**: training episodes are generated on demand while the rate limiter allows;
//!    each committed episode goes into the replay buffer and the learner runs the updates the
//!    schedule allows, broadcasting weights every `broadcast_interval_updates`.
//! 5. **Snapshots** every `snapshot_interval_steps` and at the end: collection pauses, in-flight
//!    training episodes finish, the learner catches up, saves a checkpoint and runs an evaluation
//!    round (a barrier: no weights change while the round runs, so every case sees the snapshot's
//!    policy). A run resumed from a checkpoint whose round did not complete runs that round first.
//!
//! Everything runs on one blocking thread that owns the networks; the gRPC handlers only stage and
//! deliver episodes through [`SharedState`].

pub mod evaluation;
pub mod progress;
mod training;

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use common::controller::ControllerKind;
use common::demos::DemoSet;
use common::proto::Phase;
use tokio::sync::mpsc::UnboundedReceiver;

use crate::run::config::RunConfig;
use crate::run::dir::{CsvLog, RunDir};
use crate::run::eval_csv::EvalRow;
use crate::run::metrics_csv::MetricsRow;
use crate::run::pretrain_csv::PretrainRow;
use crate::service::state::{CompletedEpisode, SharedState};
use crate::service::task_board::{WorkItem, WorkKind};
use crate::trainer::replay::ReplayBuffer;
use crate::trainer::sac::Sac;
use evaluation::EvalRound;
use progress::RunProgress;

/// How long the orchestrator blocks on its inbox when there is nothing else to do.
const IDLE_WAIT: Duration = Duration::from_millis(20);
/// Seconds between progress lines.
const PROGRESS_EVERY: Duration = Duration::from_secs(5);

/// The owner of the networks, the replay buffer and the run's artefacts.
pub struct Orchestrator {
    config: RunConfig,
    run: RunDir,
    state: Arc<SharedState>,
    inbox: UnboundedReceiver<CompletedEpisode>,
    sac: Sac,
    replay: ReplayBuffer,
    progress: RunProgress,
    eval_log: CsvLog<EvalRow>,
    metrics_log: CsvLog<MetricsRow>,
    last_progress_line: Instant,
    recent_rewards: std::collections::VecDeque<f64>,
}

/// Training episodes whose mean reward the metrics average.
const RECENT_EPISODES: usize = 20;

impl Orchestrator {
    /// An orchestrator for a new run or, with `resumed`, one continuing from a checkpoint.
    pub fn new(
        config: RunConfig,
        run: RunDir,
        state: Arc<SharedState>,
        inbox: UnboundedReceiver<CompletedEpisode>,
        resumed: Option<(Sac, ReplayBuffer, RunProgress)>,
    ) -> anyhow::Result<Self> {
        let dims = state.run.dims;
        let config = config.with_agent_seeds();
        let (sac, replay, progress) = match resumed {
            Some(parts) => parts,
            None => (
                Sac::new(
                    config.sac.clone(),
                    dims.observation_dim,
                    dims.action_dim,
                    tch::Device::Cpu,
                ),
                ReplayBuffer::new(config.replay.clone(), dims.observation_dim, dims.action_dim),
                RunProgress::default(),
            ),
        };
        let eval_log = CsvLog::append(&run.csv("eval.csv"))?;
        let metrics_log = CsvLog::append(&run.csv("metrics.csv"))?;
        Ok(Self {
            config,
            run,
            state,
            inbox,
            sac,
            replay,
            progress,
            eval_log,
            metrics_log,
            last_progress_line: Instant::now(),
            recent_rewards: std::collections::VecDeque::new(),
        })
    }

    /// Runs every remaining phase; on return the run is finished and actors are told to stop.
    pub fn run(mut self) -> anyhow::Result<RunProgress> {
        if !self.progress.pretrained {
            let demos = self.collect_demonstrations()?;
            self.pretrain(&demos)?;
            self.progress.pretrained = true;
        }
        // Version 1 after pretraining; on resume, the restored policy under the next version
        // (the new process has broadcast nothing yet).
        self.publish_policy()?;
        let step = self.progress.env_steps;
        if self.progress.evaluated_snapshot != Some(step) {
            if self.run.latest_checkpoint()? == Some(self.run.checkpoint(step)) {
                // Resumed from a checkpoint whose evaluation round did not complete.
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
        Ok(self.progress)
    }

    /// Phase 1: expert episodes from the actors, written as the demonstration set (or the set an
    /// earlier attempt of this run wrote, if it holds enough episodes of the right dimensions).
    fn collect_demonstrations(&mut self) -> anyhow::Result<DemoSet> {
        let dims = self.state.run.dims;
        let wanted = self.config.schedule.demo_episodes;
        if wanted > 0 && self.run.demos().is_file() {
            let stored = DemoSet::read(&self.run.demos())?;
            if stored.obs_dim == dims.observation_dim
                && stored.act_dim == dims.action_dim
                && stored.episodes.len() as u64 >= wanted
            {
                tracing::info!(episodes = wanted, "reusing the stored demonstrations");
                let mut demos = stored;
                demos.episodes.truncate(wanted as usize);
                return Ok(demos);
            }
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
        for index in 0..wanted {
            self.state.enqueue(WorkItem {
                kind: WorkKind::Expert,
                episode_seed: crate::trainer::seeds::expert_episode_seed(self.config.seed, index),
            });
        }
        let started = Instant::now();
        while (demos.episodes.len() as u64) < wanted {
            let Some(episode) = self.next_episode(IDLE_WAIT * 10) else {
                continue;
            };
            if matches!(episode.task.item.kind, WorkKind::Expert) {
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
        }
        demos
            .write(&self.run.demos())
            .context("writing the demonstrations")?;
        Ok(demos)
    }

    /// Phase 2: BC of the policy and the critics on the demonstrations.
    fn pretrain(&mut self, demos: &DemoSet) -> anyhow::Result<()> {
        if demos.episodes.is_empty() {
            tracing::info!("no demonstrations: pretraining skipped");
            return Ok(());
        }
        self.state.counters.set_phase(Phase::Pretraining);
        tracing::info!(
            steps = demos.steps(),
            "phase: behaviour-cloning pretraining"
        );
        let report = crate::trainer::bc::pretrain(&mut self.sac, demos, &self.config.pretrain)?;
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
    fn publish_policy(&mut self) -> anyhow::Result<()> {
        self.progress.policy_version += 1;
        let bytes = common::policy::encode_weights(&self.sac.policy.export());
        self.state
            .weights
            .publish(self.progress.policy_version, self.sac.updates_done, bytes);
        Ok(())
    }

    /// Checkpoint, then an evaluation round of the checkpointed policy (published first if the
    /// catch-up updates after the last broadcast changed it).
    fn snapshot(&mut self) -> anyhow::Result<()> {
        let published = self.state.weights.current().map(|w| w.learner_step);
        if published != Some(self.sac.updates_done) {
            self.publish_policy()?;
        }
        let dir = self.run.checkpoint(self.progress.env_steps);
        std::fs::create_dir_all(&dir)?;
        crate::trainer::checkpoint::save(&dir, &self.sac, Some(&self.replay))?;
        self.progress.save(&dir)?;
        self.run.mark_latest(&dir)?;
        tracing::info!(dir = %dir.display(), "checkpoint saved");
        self.evaluation_round()?;
        // Record the round in the checkpoint too, so a resumed run does not evaluate it again.
        self.progress.save(&dir)
    }

    /// One evaluation round of the current policy (and the reference controllers, once).
    fn evaluation_round(&mut self) -> anyhow::Result<()> {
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
        for item in items {
            self.state.enqueue(item);
        }
        while !round.is_complete() {
            let Some(episode) = self.next_episode(IDLE_WAIT * 10) else {
                continue;
            };
            match episode.task.item.kind {
                WorkKind::Evaluate { .. } => round.record(&episode.task.item, &episode.report)?,
                _ => self.accept_training(episode),
            }
        }
        for (controller, gain) in round.mean_gains() {
            tracing::info!(
                %controller,
                step = self.progress.env_steps,
                "mean evaluation gain {gain:+.2} %"
            );
        }
        round.write(
            &mut self.eval_log,
            &self.run.series(self.progress.env_steps),
        )?;
        self.progress.references_evaluated = true;
        self.progress.evaluated_snapshot = Some(self.progress.env_steps);
        Ok(())
    }

    /// The next completed episode, waiting at most `wait`; also expires dead actors' leases.
    fn next_episode(&mut self, wait: Duration) -> Option<CompletedEpisode> {
        self.state.expire(Instant::now());
        match self.inbox.try_recv() {
            Ok(episode) => Some(episode),
            Err(_) => {
                std::thread::sleep(wait);
                self.inbox.try_recv().ok()
            }
        }
    }

    /// Inserts a committed training episode into the replay buffer.
    fn accept_training(&mut self, episode: CompletedEpisode) {
        if !matches!(episode.task.item.kind, WorkKind::Training { .. }) {
            tracing::warn!(kind = ?episode.task.item.kind, "unexpected episode outside its phase; ignored");
            return;
        }
        let transitions = &episode.task.transitions;
        if let Err(error) = self.replay.insert(transitions) {
            tracing::error!(%error, "replay insert failed; episode dropped");
            return;
        }
        self.progress.env_steps += transitions.len() as u64;
        if self.recent_rewards.len() == RECENT_EPISODES {
            self.recent_rewards.pop_front();
        }
        let steps = f64::from(episode.report.steps.max(1));
        self.recent_rewards
            .push_back(episode.report.episode_return / steps);
    }
}
