//! The orchestrator's side of the fine-tuning options (`crate::trainer::finetune`): the once-only
//! calibration after pretraining, and the demonstrations the online updates draw on (read again
//! from `demos/demos.bin` when a run resumes).

use common::demos::DemoSet;

use super::Orchestrator;
use crate::trainer::finetune::{calibrate, DemoRows, FineTuner};

impl Orchestrator {
    /// The demonstrations an earlier attempt of this run stored, if they hold the episodes the
    /// schedule asks for with the run's dimensions (cut to that many).
    pub(super) fn stored_demos(&self) -> anyhow::Result<Option<DemoSet>> {
        let dims = self.state.run.dims;
        let wanted = self.config.schedule.demo_episodes;
        if wanted == 0 || !self.run.demos().is_file() {
            return Ok(None);
        }
        let mut stored = DemoSet::read(&self.run.demos())?;
        let fits = stored.obs_dim == dims.observation_dim
            && stored.act_dim == dims.action_dim
            && stored.episodes.len() as u64 >= wanted;
        if !fits {
            return Ok(None);
        }
        stored.episodes.truncate(wanted as usize);
        Ok(Some(stored))
    }

    /// After pretraining: α, the target entropy and the critics' soft Bellman updates as
    /// `[finetune]` asks (nothing with the paper's settings or without demonstrations).
    pub(super) fn calibrate_for_finetuning(&mut self, demos: &DemoSet) {
        let settings = self.config.finetune.resolve();
        if settings.is_paper() {
            return;
        }
        let Some(rows) = DemoRows::new(demos, settings.seed) else {
            tracing::info!("no demonstrations: the fine-tuning calibration is skipped");
            return;
        };
        let done = calibrate(&mut self.sac, &rows, &settings, self.config.sac.batch_size);
        tracing::info!(
            alpha = ?done.alpha,
            target_entropy = ?done.target_entropy,
            critic_td_loss = ?done.critic_td_loss,
            "fine-tuning calibration done"
        );
    }

    /// The online side of `[finetune]`, holding the demonstrations only if an option draws on
    /// them.
    pub(super) fn online_finetuner(&self, demos: Option<&DemoSet>) -> FineTuner {
        let settings = self.config.finetune.resolve();
        let demos = demos.filter(|_| settings.samples_demos_online());
        let clip = self.config.pretrain.policy.action_clip_eps;
        FineTuner::new(settings, demos, clip)
    }
}
