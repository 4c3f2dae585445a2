//! Fine-tuning options: ways to move from the pretrained agent to online SAC without losing what
//! behaviour cloning gave (docs/training.md, "Fine-tuning options"). Every option is off by
//! default, so a run reproduces the paper unless its config asks otherwise.
//!
//! Why they exist: with the paper's settings the pretrained agent falls far below its starting
//! point in the first thousands of online updates. Two mismatches meet there. The critics were
//! fitted to Monte-Carlo returns of the expert's actions only, so what they say about any other
//! action is extrapolation, and the policy gradient follows it; and those targets have no entropy
//! term, while SAC's soft targets charge `α log π` per step, which with α₀ = 1 and the cloned
//! policy's `|log π|` of order 1 is tens of times larger than the reward (a relative power change
//! of a few percent per step). The options attack each part:
//!
//! | option | what it does | after |
//! |---|---|---|
//! | `alpha_start = "matched"` | α₀ makes the entropy term a share of the reward scale | SAC's α as a temperature (Haarnoja et al. 2018) |
//! | `target_entropy = "pretrained"` | α tunes towards the cloned policy's entropy, not −dim(A) | |
//! | `tune_alpha = false` | α stays where it starts | SAC with a fixed temperature (Haarnoja et al. 2018, first version) |
//! | `critic_td_updates` | critic-only soft Bellman updates on the demonstrations, same targets and truncation handling as online | |
//! | `critic_warmup_updates` | the first online updates train critics and α only | warm-up phases of offline-to-online RL |
//! | `demo_share` | that share of every batch comes from the demonstrations | symmetric sampling (RLPD, Ball et al. 2023) |
//! | `bc_weight`, `bc_hold_updates`, `bc_decay_updates`, `bc_floor` | a behaviour-cloning term in the policy loss, held, then fading to a floor (zero by default) | DAPG (Rajeswaran et al. 2018), TD3+BC (Fujimoto & Gu 2021) |
//! | `bc_loss = "mean_squared"` | that term on the mean action only, leaving σ to SAC | TD3+BC's squared error |
//! | `conservative_weight` | a penalty on the critics' values of the policy's own actions against the data's | CQL (Kumar et al. 2020), one policy sample as its proposal |
//! | `bc_q_filter = true` | the cloning term counts only rows where the critics value the demonstrated action above the policy's own | the Q-filter (Nair et al. 2018) |
//! | `backup_entropy = false` | the critics' target drops `−α log π(a'|s')`: the pretrained critic's Monte-Carlo returns had no entropy term | RLPD (Ball et al. 2023), WSRL (Zhou et al. 2024) |
//! | `target_entropy_scale` | α aims at that multiple of the configured target entropy (−dim(A)) | RLPD's −dim(A)/2 |
//!
//! `preset = "safe"` combines them ([`Finetune::SAFE`]).
//!
//! * [`config`]: the `[finetune]` table, the presets, validation.
//! * [`demo_rows`]: the demonstrations as a table of rows with stateless seeded draws.
//! * [`calibrate`]: the once-only part between pretraining and online training.

pub mod calibrate;
pub mod config;
pub mod demo_rows;

use common::demos::DemoSet;
use common::transitions::Transitions;

use crate::trainer::replay::ReplayBuffer;
use crate::trainer::sac::{BcTerm, Sac, UpdateMetrics, UpdatePlan};
pub use calibrate::{calibrate, scale_target_entropy, Calibration};
pub use config::{AlphaStart, BcLoss, Finetune, FinetuneConfig, Preset, TargetEntropy};
pub use demo_rows::{DemoRows, DrawPurpose};

/// The online side of the options: which rows a batch holds and what an update trains.
#[derive(Debug, Clone)]
pub struct FineTuner {
    /// The resolved options.
    pub settings: Finetune,
    demos: Option<DemoRows>,
    action_clip_eps: f64,
}

impl FineTuner {
    /// The options `settings` with the run's demonstrations (`None` or empty: the options that
    /// draw on them do nothing); `action_clip_eps` as in policy behaviour cloning.
    pub fn new(settings: Finetune, demos: Option<&DemoSet>, action_clip_eps: f64) -> Self {
        let demos = demos.and_then(|d| DemoRows::new(d, settings.seed));
        Self {
            settings,
            demos,
            action_clip_eps,
        }
    }

    /// The demonstration rows, if the run has any.
    pub fn demos(&self) -> Option<&DemoRows> {
        self.demos.as_ref()
    }

    /// The batch of the update numbered `updates_done`: `batch_size` replay rows, or with a
    /// demonstration share that many demonstration rows after the replay rows. `None` while the
    /// buffer holds too few rows.
    pub fn batch(
        &self,
        replay: &mut ReplayBuffer,
        batch_size: usize,
        updates_done: u64,
    ) -> Option<Transitions> {
        let from_demos = self.settings.demo_rows(batch_size);
        let Some(demos) = self.demos.as_ref().filter(|_| from_demos > 0) else {
            return replay.sample(batch_size);
        };
        let mut batch = replay.sample(batch_size - from_demos)?;
        let share = demos.sample(from_demos, DrawPurpose::BatchShare, updates_done);
        batch
            .append(&share)
            .expect("demonstrations have the agent's dimensions");
        Some(batch)
    }

    /// One online update on `batch`: the paper's, or with the policy frozen during the warm-up and
    /// the behaviour-cloning term while its weight is above zero.
    pub fn update(&self, sac: &mut Sac, batch: &Transitions) -> UpdateMetrics {
        Self::update_population(&[self], sac, batch)[0]
    }

    /// One online update of a population whose member p has the options `tuners[p]`: `batch`
    /// holds the members' rows member by member. The members share the options' schedule (the
    /// population is built so: `crate::records::population`), so one plan serves them all; each
    /// member's cloning term draws on its own demonstrations.
    ///
    /// # Panics
    /// If the cloning term is on and only some members have demonstrations.
    pub fn update_population(
        tuners: &[&FineTuner],
        sac: &mut Sac,
        batch: &Transitions,
    ) -> Vec<UpdateMetrics> {
        let settings = &tuners[0].settings;
        let u = sac.updates_done;
        let weight = settings.bc_weight_at(u);
        let rows = batch.len() / tuners.len();
        let with_demos = tuners.iter().filter(|t| t.demos.is_some()).count();
        let cloning_rows = if weight > 0.0 && with_demos > 0 {
            assert_eq!(
                with_demos,
                tuners.len(),
                "a population's cloning term needs every member's demonstrations"
            );
            let mut all = Transitions::with_capacity(batch.obs_dim, batch.act_dim, batch.len());
            for tuner in tuners {
                let demos = tuner.demos.as_ref().expect("counted above");
                all.append(&demos.sample(rows, DrawPurpose::CloningTerm, u))
                    .expect("demonstrations have the agent's dimensions");
            }
            Some(all)
        } else {
            None
        };
        let plan = UpdatePlan {
            train_policy: settings.trains_policy(u),
            train_alpha: settings.tune_alpha,
            bc: cloning_rows.as_ref().map(|demos| BcTerm {
                demos,
                weight,
                loss: settings.bc_loss,
                action_clip_eps: tuners[0].action_clip_eps,
                q_filter: settings.bc_q_filter,
            }),
            conservative_weight: settings.conservative_weight,
            backup_entropy: settings.backup_entropy,
        };
        sac.update_members(batch, &plan)
    }
}
