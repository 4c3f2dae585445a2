//! Training work on demand. An actor that finds nothing queued for it is reported to the
//! orchestrator as an asker; while collection is open, the orchestrator queues one training episode
//! per asker that holds a recent enough policy, as long as the rate limiter lets actors collect and
//! the step budget is not spent. Askers the limiter holds back stay on the list and are served
//! after the next updates; nothing is generated for an actor that could not take it (one still
//! waiting for its first weights), so no work piles up behind a closed gate.
//!
//! In a population each agent has its own limiter and budget; the episodes go to the agents in
//! turn, skipping those whose limiter holds them back or whose budget is spent. The budget counts
//! the episodes still running too (at the mean length of those committed so far), so that many
//! actors do not carry an agent far past a snapshot step.

use std::collections::BTreeMap;

use crate::service::rate_limiter::RateLimiter;
use crate::service::task_board::{AgentTag, WorkItem};
use crate::trainer::seeds::training_episode_seed;

/// The state of online collection: open or closed, and who is waiting for work.
#[derive(Debug, Default)]
pub struct Collection {
    open: bool,
    min_policy_version: u64,
    /// Per agent: the committed training transitions after which it gets no more episodes.
    budgets: Vec<u64>,
    /// Actor id → policy version it held when it asked.
    askers: BTreeMap<u64, u64>,
    /// The agent that got the last episode.
    last_served: usize,
    /// Per agent: training episodes handed out since the last opening and not yet committed.
    in_flight: Vec<u64>,
    /// Steps and number of the training episodes committed so far (their mean length).
    committed: (u64, u64),
}

/// What collection needs of one agent.
pub struct Collector<'a> {
    /// Its rate limiter (its inserts and updates).
    pub limiter: &'a RateLimiter,
    /// Its tag and run seed, for the work items.
    pub tag: AgentTag,
    /// Its count of training episodes handed out, which numbers their seeds.
    pub next_episode: &'a mut u64,
}

impl Collection {
    /// Opens collection: episodes need policy `min_policy_version`; agent p gets none once
    /// `budgets[p]` training transitions of it are committed.
    pub fn open(&mut self, min_policy_version: u64, budgets: Vec<u64>) {
        self.open = true;
        self.min_policy_version = min_policy_version;
        // Nothing runs across a closing: the orchestrator waits for every training episode.
        self.in_flight = vec![0; budgets.len()];
        self.budgets = budgets;
    }

    /// Stops generating training work (askers are kept for the next opening).
    pub fn close(&mut self) {
        self.open = false;
    }

    /// Records that `actor_id`, holding `policy_version`, found no work.
    pub fn asked(&mut self, actor_id: u64, policy_version: u64) {
        self.askers.insert(actor_id, policy_version);
    }

    /// Records that a training episode of `agent` with `steps` transitions committed.
    pub fn committed(&mut self, agent: usize, steps: u64) {
        if let Some(running) = self.in_flight.get_mut(agent) {
            *running = running.saturating_sub(1);
        }
        self.committed.0 += steps;
        self.committed.1 += 1;
    }

    /// Forgets an actor that left.
    pub fn forget(&mut self, actor_id: u64) {
        self.askers.remove(&actor_id);
    }

    /// The training episodes to queue now, one per asker that can take one, each for the next
    /// agent in turn that may collect.
    pub fn generate(&mut self, agents: &mut [Collector<'_>]) -> Vec<WorkItem> {
        let mut items = Vec::new();
        if !self.open {
            return items;
        }
        while let Some((&actor_id, &held)) = self.askers.first_key_value() {
            let Some(index) = self.next_agent(agents) else {
                break;
            };
            self.askers.remove(&actor_id);
            if held < self.min_policy_version {
                // It asks again once it holds the weights.
                continue;
            }
            let agent = &mut agents[index];
            let seed = training_episode_seed(agent.tag.run_seed, *agent.next_episode);
            *agent.next_episode += 1;
            items.push(WorkItem::training(agent.tag, self.min_policy_version, seed));
            self.in_flight[index] += 1;
            self.last_served = index;
        }
        items
    }

    /// The first agent after the last one served whose budget is not spent (counting its
    /// running episodes) and whose limiter lets it collect.
    fn next_agent(&self, agents: &[Collector<'_>]) -> Option<usize> {
        let n = agents.len();
        let mean_steps = self.committed.0.checked_div(self.committed.1).unwrap_or(0);
        (1..=n).map(|k| (self.last_served + k) % n).find(|&i| {
            let limiter = agents[i].limiter;
            let running = self.in_flight.get(i).copied().unwrap_or(0) * mean_steps;
            let budget = self.budgets.get(i).copied().unwrap_or(0);
            limiter.inserted() + running < budget && limiter.may_collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::rate_limiter::RateLimiterConfig;
    use crate::trainer::sac::SacConfig;

    /// One update per insert from the first insert on.
    fn limiter(tolerance_updates: u64) -> RateLimiter {
        let sac = SacConfig {
            learning_starts: 0,
            gradient_steps_per_insert: 1.0,
            ..SacConfig::default()
        };
        RateLimiter::new(
            sac.update_schedule(),
            &RateLimiterConfig { tolerance_updates },
        )
    }

    fn tag(index: u32, run_seed: u64) -> AgentTag {
        AgentTag { index, run_seed }
    }

    #[test]
    fn one_episode_per_asker_that_can_take_it_while_open() {
        let limiter = limiter(1000);
        let mut collection = Collection::default();
        let mut next = 7;
        collection.asked(1, 3);
        let mut agents = [Collector {
            limiter: &limiter,
            tag: tag(0, 5),
            next_episode: &mut next,
        }];
        assert!(collection.generate(&mut agents).is_empty(), "closed");
        collection.open(1, vec![100]);
        collection.asked(2, 0);
        collection.asked(1, 3);
        let items = collection.generate(&mut agents);
        assert_eq!(
            items,
            vec![WorkItem::training(
                tag(0, 5),
                1,
                training_episode_seed(5, 7)
            )]
        );
        // Both askers were answered: actor 2 (no weights yet) gets nothing and is not kept.
        assert!(collection.generate(&mut agents).is_empty());
        assert_eq!(next, 8);
    }

    #[test]
    fn askers_wait_while_the_budget_is_spent_or_the_learner_is_behind() {
        let limiter = limiter(0);
        let mut collection = Collection::default();
        let mut next = 0;
        collection.open(1, vec![10]);
        collection.asked(1, 1);
        limiter.record_inserts(5);
        // Updates are due (the learner is behind by more than the tolerance of 0).
        assert!(!limiter.may_collect());
        let mut agents = [Collector {
            limiter: &limiter,
            tag: tag(0, 0),
            next_episode: &mut next,
        }];
        assert!(collection.generate(&mut agents).is_empty());
        while limiter.updates_due() > 0 {
            limiter.record_update();
        }
        assert_eq!(collection.generate(&mut agents).len(), 1);
        collection.asked(1, 1);
        limiter.record_inserts(5);
        while limiter.updates_due() > 0 {
            limiter.record_update();
        }
        assert!(
            collection.generate(&mut agents).is_empty(),
            "budget of 10 spent"
        );
        assert_eq!(next, 1);
    }

    #[test]
    fn running_episodes_count_against_the_budget_once_their_length_is_known() {
        let limiter = limiter(1000);
        let mut collection = Collection::default();
        let mut next = 0;
        let mut agents = [Collector {
            limiter: &limiter,
            tag: tag(0, 0),
            next_episode: &mut next,
        }];
        collection.open(1, vec![250]);
        collection.committed(0, 100);
        limiter.record_inserts(100);
        for actor in 1..=4 {
            collection.asked(actor, 1);
        }
        // 100 committed + one running episode of ≈ 100 steps: room for one more below 250.
        assert_eq!(collection.generate(&mut agents).len(), 2);
        collection.committed(0, 100);
        limiter.record_inserts(100);
        assert!(
            collection.generate(&mut agents).is_empty(),
            "200 + 100 running"
        );
        collection.committed(0, 100);
        limiter.record_inserts(100);
        assert!(collection.generate(&mut agents).is_empty(), "budget spent");
    }

    #[test]
    fn a_population_is_served_in_turn_skipping_agents_held_back_or_done() {
        let limiters = [limiter(1000), limiter(0), limiter(1000)];
        let mut collection = Collection::default();
        let mut next = [0, 0, 0];
        collection.open(1, vec![100, 100, 10]);
        // Agent 1's learner is behind; agent 2 has spent its budget.
        limiters[1].record_inserts(5);
        limiters[2].record_inserts(10);
        for actor in 1..=3 {
            collection.asked(actor, 1);
        }
        let [a, b, c] = &mut next;
        let mut agents: Vec<Collector<'_>> = [a, b, c]
            .into_iter()
            .zip(&limiters)
            .enumerate()
            .map(|(i, (next_episode, limiter))| Collector {
                limiter,
                tag: tag(i as u32, 40 + i as u64),
                next_episode,
            })
            .collect();
        let items = collection.generate(&mut agents);
        let served: Vec<u32> = items.iter().map(|i| i.agent.index).collect();
        assert_eq!(served, vec![0, 0, 0], "only agent 0 may collect");
        while limiters[1].updates_due() > 0 {
            limiters[1].record_update();
        }
        for actor in 1..=3 {
            collection.asked(actor, 1);
        }
        let items = collection.generate(&mut agents);
        let served: Vec<u32> = items.iter().map(|i| i.agent.index).collect();
        assert_eq!(
            served,
            vec![1, 0, 1],
            "in turn from the one after the last served"
        );
        assert_eq!(items[0].episode_seed, training_episode_seed(41, 0));
        assert_eq!(items[2].episode_seed, training_episode_seed(41, 1));
        drop(agents);
        assert_eq!(next, [4, 2, 0]);
    }
}
