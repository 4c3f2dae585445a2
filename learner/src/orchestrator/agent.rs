//! One agent of a run: what is its own when a learner trains several agents at once (a
//! population, docs/training.md "Populations"): its config and seed, its folder with its logs and
//! checkpoints, its replay buffer, its counters and its fine-tuning options. Its networks are one
//! member of the orchestrator's [`Sac`]; a single-agent run is a population of one.

use crate::records::config::RunConfig;
use crate::records::dir::{CsvLog, RunDir};
use crate::records::eval_csv::EvalRow;
use crate::records::metrics_csv::MetricsRow;
use crate::records::training_csv::TrainingRow;
use crate::service::task_board::AgentTag;
use crate::service::validation::Dimensions;
use crate::trainer::finetune::FineTuner;
use crate::trainer::replay::ReplayBuffer;
use crate::trainer::sac::Sac;

use super::progress::RunProgress;

/// Where an agent starts.
pub enum Start {
    /// From the beginning: demonstrations first (those an earlier attempt of the run stored are
    /// used again).
    Fresh,
    /// A run continuing from a checkpoint.
    Checkpoint(Box<(Sac, ReplayBuffer, RunProgress)>),
}

/// What the orchestrator needs to start one agent: its run's config, its folder and where it
/// starts.
pub struct AgentSetup {
    /// The run's config.
    pub config: RunConfig,
    /// The run's folder.
    pub run: RunDir,
    /// Fresh or from a checkpoint.
    pub start: Start,
}

/// An agent's own state in the orchestrator.
pub(super) struct Agent {
    /// Its run's config, with the agent's stream seeds derived (`RunConfig::with_agent_seeds`).
    pub config: RunConfig,
    /// Its run folder.
    pub run: RunDir,
    /// Its replay buffer.
    pub replay: ReplayBuffer,
    /// Its counters (saved with each checkpoint).
    pub progress: RunProgress,
    /// What its online updates train and which rows their batches hold (`[finetune]`).
    pub finetuner: FineTuner,
    /// `(env_steps, updates)` of its newest checkpoint on disk.
    pub saved: Option<(u64, u64)>,
    /// Its `eval.csv`.
    pub eval_log: CsvLog<EvalRow>,
    /// Its `metrics.csv`.
    pub metrics_log: CsvLog<MetricsRow>,
    /// Its `training.csv`.
    pub training_log: CsvLog<TrainingRow>,
    /// Its tag on work items (index and run seed).
    pub tag: AgentTag,
}

impl Agent {
    /// The agent of `setup`, number `index` in the population, and its networks (fresh, or the
    /// checkpoint's).
    pub fn new(index: usize, setup: AgentSetup, dims: Dimensions) -> anyhow::Result<(Self, Sac)> {
        let config = setup.config.with_agent_seeds();
        let (saved, (sac, replay, progress)) = match setup.start {
            Start::Fresh => (
                None,
                (
                    Sac::new(
                        config.sac.clone(),
                        dims.observation_dim,
                        dims.action_dim,
                        tch::Device::Cpu,
                    ),
                    ReplayBuffer::new(config.replay.clone(), dims.observation_dim, dims.action_dim),
                    RunProgress::default(),
                ),
            ),
            Start::Checkpoint(parts) => (Some((parts.2.env_steps, parts.0.updates_done)), *parts),
        };
        // Without demonstrations until the run has them (`phases` sets them once known).
        let finetuner = FineTuner::new(
            config.finetune.resolve(),
            None,
            config.pretrain.policy.action_clip_eps,
        );
        let agent = Self {
            eval_log: CsvLog::append(&setup.run.csv("eval.csv"))?,
            metrics_log: CsvLog::append(&setup.run.csv("metrics.csv"))?,
            training_log: CsvLog::append(&setup.run.csv("training.csv"))?,
            tag: AgentTag {
                index: index as u32,
                run_seed: config.seed,
            },
            config,
            run: setup.run,
            replay,
            progress,
            finetuner,
            saved,
        };
        Ok((agent, sac))
    }

    /// The run's name (its folder's).
    pub fn name(&self) -> &str {
        &self.config.name
    }
}

/// The population of `members` (a single agent as it is).
pub(super) fn population_of(mut members: Vec<Sac>) -> Sac {
    if members.len() == 1 {
        members.pop().expect("one member")
    } else {
        Sac::from_members(&members)
    }
}
