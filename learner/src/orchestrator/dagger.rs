//! DAgger's rounds in phase 2 (`[pretrain.dagger]`, [`crate::trainer::bc::dagger`]): after the
//! first cloning, each round publishes the policy cloned so far, has the actors run it on
//! training conditions while the expert labels every step (`CollectLabels` tasks), writes the
//! labelled episodes as `demos/dagger_round_<k>.bin`, and clones the policy again on the
//! demonstrations and every round's labels.
//!
//! A run stopped during the rounds pretrains again when resumed (as a stop during pretraining
//! always did): the cloning is a fixed function of its data and seeds, so the rounds whose label
//! files are complete are replayed from them, giving the same policies under the same versions,
//! and the round it was in is collected again.

use anyhow::Context;
use common::demos::DemoSet;
use common::proto::Phase;

use super::{Orchestrator, Phased};
use crate::records::dir::CsvLog;
use crate::service::task_board::WorkItem;
use crate::trainer::bc::pretrain_policy;
use crate::trainer::sac::Sac;

/// One row of `dagger.csv`: a round of DAgger.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DaggerRow {
    /// The round, from 1.
    pub round: u64,
    /// The policy version its labelling episodes ran.
    pub policy_version: u64,
    /// β: the expert's share of the steps.
    pub expert_share: f64,
    /// Labelled steps of the round.
    pub labelled_steps: usize,
    /// Mean |label − the policy's mean action| over the round's states, before cloning again.
    pub label_gap: f64,
    /// The same after cloning on everything so far.
    pub label_gap_after: f64,
    /// Steps the policy was cloned on (demonstrations and every round's labels).
    pub cloned_steps: usize,
}

impl Orchestrator {
    /// The DAgger rounds of agent `index`, on its pretrained networks `member` and its
    /// demonstrations; nothing without rounds or demonstrations.
    pub(super) fn dagger(&mut self, index: usize, member: &mut Sac, demos: &DemoSet) -> Phased<()> {
        let config = self.agents[index].config.pretrain.dagger.clone();
        if config.rounds == 0 || demos.episodes.is_empty() {
            return Ok(());
        }
        let who = self.who(index);
        self.state.counters.set_phase(Phase::Pretraining);
        // Every attempt clones from the start and replays the rounds done: their log starts over.
        let log_path = self.agents[index].run.csv("dagger.csv");
        if log_path.is_file() {
            std::fs::remove_file(&log_path)
                .with_context(|| format!("removing {}", log_path.display()))?;
        }
        let mut log = CsvLog::append(&log_path)?;
        // The demonstrations and every round's labels so far: what the policy is cloned on.
        let mut all = demos.clone();
        for round in 1..=config.rounds {
            let version = self.publish_member(index, member);
            let share = config.expert_share(round);
            let labels = match self.stored_labels(index, round)? {
                Some(stored) => {
                    tracing::info!(round, "{who}DAgger: reusing the stored labels");
                    stored
                }
                None => {
                    tracing::info!(
                        round,
                        version,
                        expert_share = share,
                        "{who}DAgger: labelling episodes"
                    );
                    let agent = &self.agents[index];
                    let (tag, seed) = (agent.tag, agent.config.seed);
                    let items = (0..config.episodes_per_round)
                        .map(|k| {
                            let episode_seed =
                                crate::trainer::seeds::labelling_episode_seed(seed, round, k);
                            WorkItem::labels(tag, version, share, episode_seed)
                        })
                        .collect();
                    let labels = self.collect_set(index, items, "DAgger labels")?;
                    let path = self.agents[index].run.dagger_labels(round);
                    labels
                        .write(&path)
                        .with_context(|| format!("writing {}", path.display()))?;
                    labels
                }
            };
            let gap_before = label_gap(member, &labels);
            all.episodes.extend(labels.episodes.iter().cloned());
            let shutdown = self.shutdown.clone();
            let keep_going = move || !shutdown.is_requested();
            let settings = &self.agents[index].config.pretrain.policy;
            let report = pretrain_policy(
                &mut member.policy,
                &all,
                settings,
                member.device,
                &keep_going,
            )?;
            self.check_stop()?;
            let row = DaggerRow {
                round,
                policy_version: version,
                expert_share: share,
                labelled_steps: labels.steps(),
                label_gap: gap_before,
                label_gap_after: label_gap(member, &labels),
                cloned_steps: all.steps(),
            };
            tracing::info!(
                round,
                label_gap = row.label_gap,
                label_gap_after = row.label_gap_after,
                validation_action_error = report.validation_action_error,
                "{who}DAgger round done"
            );
            log.row(&row)?;
        }
        Ok(())
    }

    /// The labels of round `round` an earlier attempt of the run wrote in full, if any.
    fn stored_labels(&self, index: usize, round: u64) -> anyhow::Result<Option<DemoSet>> {
        let agent = &self.agents[index];
        let path = agent.run.dagger_labels(round);
        if !path.is_file() {
            return Ok(None);
        }
        let stored = DemoSet::read(&path)?;
        let dims = self.state.run.dims;
        let whole = stored.obs_dim == dims.observation_dim
            && stored.act_dim == dims.action_dim
            && stored.episodes.len() as u64 == agent.config.pretrain.dagger.episodes_per_round;
        Ok(whole.then_some(stored))
    }

    /// Broadcasts `member`'s policy as agent `index`'s next version; returns the version.
    fn publish_member(&mut self, index: usize, member: &Sac) -> u64 {
        let progress = &mut self.agents[index].progress;
        progress.policy_version += 1;
        let bytes = common::policy::encode_weights(&member.policy.export_member(0));
        self.state.agents[index].weights.publish(
            progress.policy_version,
            member.updates_done,
            bytes,
        );
        progress.policy_version
    }
}

/// Mean |label − tanh μ(s)| over every step and turbine of `labels`, under `member`'s policy.
fn label_gap(member: &mut Sac, labels: &DemoSet) -> f64 {
    let obs: Vec<f32> = labels
        .episodes
        .iter()
        .flat_map(|e| e.obs.iter().copied())
        .collect();
    let wanted: Vec<f32> = labels
        .episodes
        .iter()
        .flat_map(|e| e.actions.iter().copied())
        .collect();
    if wanted.is_empty() {
        return 0.0;
    }
    // The deterministic action draws no noise: the networks' random stream is left as it was.
    let mean = member.act(&obs, true);
    let total: f64 = mean
        .iter()
        .zip(&wanted)
        .map(|(a, b)| f64::from((a - b).abs()))
        .sum();
    total / wanted.len() as f64
}
