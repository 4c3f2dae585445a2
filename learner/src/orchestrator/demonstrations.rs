//! Phase 1, and every later batch of whole episodes pretraining asks the actors for (DAgger's
//! labelling rounds, [`super::dagger`]): work items out, episodes back, kept by episode number
//! rather than by arrival, so the set (and so the pretraining's splits and shuffles) is the same
//! whichever actor finished which episode first.

use std::time::Instant;

use anyhow::Context;
use common::demos::DemoSet;
use common::proto::{task, Phase};
use common::transitions::Transitions;

use super::{Orchestrator, Phased};
use crate::service::task_board::WorkItem;

impl Orchestrator {
    /// Phase 1 for agent `index`: expert episodes from the actors, written as its demonstration
    /// set (or the set an earlier attempt of its run wrote, if it holds enough episodes of the
    /// right dimensions).
    pub(super) fn collect_demonstrations(&mut self, index: usize) -> Phased<DemoSet> {
        let who = self.who(index);
        let agent = &self.agents[index];
        let wanted = agent.config.schedule.demo_episodes;
        if let Some(demos) = self.stored_demos(index)? {
            tracing::info!(episodes = wanted, "{who}reusing the stored demonstrations");
            return Ok(demos);
        }
        if wanted == 0 {
            return Ok(self.empty_set());
        }
        self.state.counters.set_phase(Phase::Demonstrations);
        tracing::info!(episodes = wanted, "{who}phase: expert demonstrations");
        let (tag, seed) = (agent.tag, agent.config.seed);
        let yaws = agent.config.pretrain.initial_yaw_range_deg;
        let items = (0..wanted)
            .map(|episode| {
                let episode_seed = crate::trainer::seeds::expert_episode_seed(seed, episode);
                WorkItem::expert(tag, episode_seed).with_initial_yaws(yaws)
            })
            .collect();
        let demos = self.collect_set(index, items, "demonstrations")?;
        demos
            .write(&self.agents[index].run.demos())
            .context("writing the demonstrations")?;
        Ok(demos)
    }

    /// A set of no episodes, in the run's dimensions.
    pub(super) fn empty_set(&self) -> DemoSet {
        let dims = self.state.run.dims;
        DemoSet {
            obs_dim: dims.observation_dim,
            act_dim: dims.action_dim,
            episodes: Vec::new(),
        }
    }

    /// Hands `items` (episodes of one kind for agent `index`, each with its own seed) to the
    /// actors and returns their episodes in the order of `items`, each closed as a whole episode
    /// (terminal unless truncated, as the demonstration file keeps it). `what` names them in the
    /// progress lines.
    pub(super) fn collect_set(
        &mut self,
        index: usize,
        items: Vec<WorkItem>,
        what: &str,
    ) -> Phased<DemoSet> {
        let who = self.who(index);
        let wanted = items.len();
        let kind = |work: &task::Work| std::mem::discriminant(work);
        let Some(expected_kind) = items.first().map(|i| kind(&i.work)) else {
            return Ok(self.empty_set());
        };
        let seeds: Vec<u64> = items.iter().map(|i| i.episode_seed).collect();
        self.state.enqueue(items);
        let mut arrived = std::collections::BTreeMap::<usize, Transitions>::new();
        let mut steps = 0;
        let started = Instant::now();
        while arrived.len() < wanted {
            let Some(episode) = self.next_episode()? else {
                continue;
            };
            if kind(&episode.task.item.work) != expected_kind {
                tracing::warn!(work = ?episode.task.item.work, "unexpected episode while collecting {what}; ignored");
                continue;
            }
            let seed = episode.task.item.episode_seed;
            let Some(number) = seeds.iter().position(|&s| s == seed) else {
                tracing::warn!(
                    seed,
                    "an episode of another seed while collecting {what}; ignored"
                );
                continue;
            };
            let mut transitions = episode.task.transitions;
            transitions.close_episode();
            steps += transitions.len();
            arrived.insert(number, transitions);
            let done = arrived.len();
            tracing::info!(
                "{who}{what}: {done}/{wanted} episodes, {steps} steps, {:.1} episodes/min",
                done as f64 / started.elapsed().as_secs_f64() * 60.0
            );
        }
        let mut set = self.empty_set();
        set.episodes = arrived.into_values().collect();
        Ok(set)
    }
}
