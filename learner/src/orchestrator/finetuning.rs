//! The orchestrator's side of the fine-tuning options (`crate::trainer::finetune`): the once-only
//! calibration after pretraining, and the demonstrations the online updates draw on (read again
//! from `demos/demos.bin` when a run resumes).

use common::demos::DemoSet;

use super::Orchestrator;
use crate::trainer::finetune::{calibrate, scale_target_entropy, DemoRows, FineTuner};
use crate::trainer::sac::Sac;

impl Orchestrator {
    /// The demonstrations an earlier attempt of agent `index`'s run stored, if they hold the
    /// episodes its schedule asks for with the run's dimensions (cut to that many).
    pub(super) fn stored_demos(&self, index: usize) -> anyhow::Result<Option<DemoSet>> {
        let dims = self.state.run.dims;
        let agent = &self.agents[index];
        let wanted = agent.config.schedule.demo_episodes;
        if wanted == 0 || !agent.run.demos().is_file() {
            return Ok(None);
        }
        let mut stored = DemoSet::read(&agent.run.demos())?;
        let fits = stored.obs_dim == dims.observation_dim
            && stored.act_dim == dims.action_dim
            && stored.episodes.len() as u64 >= wanted;
        if !fits {
            return Ok(None);
        }
        stored.episodes.truncate(wanted as usize);
        Ok(Some(stored))
    }

    /// After agent `index`'s pretraining: α, the target entropy and the critics' soft Bellman
    /// updates of its networks (`member`) as `[finetune]` asks (nothing with the paper's settings
    /// or without demonstrations).
    pub(super) fn calibrate_for_finetuning(&self, index: usize, member: &mut Sac, demos: &DemoSet) {
        let config = &self.agents[index].config;
        let settings = config.finetune.resolve();
        if settings.is_paper() {
            return;
        }
        // Demonstrations or not: the None arm's α aims at the scaled target too.
        if let Some(target) = scale_target_entropy(member, &settings) {
            tracing::info!(target_entropy = target, "target entropy scaled");
        }
        let Some(rows) = DemoRows::new(demos, settings.seed) else {
            tracing::info!("no demonstrations: the fine-tuning calibration is skipped");
            return;
        };
        let done = calibrate(member, &rows, &settings, config.sac.batch_size);
        tracing::info!(
            alpha = ?done.alpha,
            target_entropy = ?done.target_entropy,
            critic_td_loss = ?done.critic_td_loss,
            "fine-tuning calibration done"
        );
    }

    /// The online side of agent `index`'s `[finetune]`, holding the demonstrations only if an
    /// option draws on them.
    pub(super) fn online_finetuner(&self, index: usize, demos: Option<&DemoSet>) -> FineTuner {
        let config = &self.agents[index].config;
        let settings = config.finetune.resolve();
        let demos = demos.filter(|_| settings.samples_demos_online());
        let clip = config.pretrain.policy.action_clip_eps;
        FineTuner::new(settings, demos, clip)
    }
}
