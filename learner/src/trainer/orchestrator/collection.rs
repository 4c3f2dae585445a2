//! Training work on demand. An actor that finds nothing queued for it is reported to the
//! orchestrator as an asker; while collection is open, the orchestrator queues one training episode
//! per asker that holds a recent enough policy, as long as the rate limiter lets actors collect and
//! the step budget is not spent. Askers the limiter holds back stay on the list and are served
//! after the next updates; nothing is generated for an actor that could not take it (one still
//! waiting for its first weights), so no work piles up behind a closed gate.

use std::collections::BTreeMap;

use crate::service::rate_limiter::RateLimiter;
use crate::service::task_board::WorkItem;
use crate::trainer::seeds::training_episode_seed;

/// The state of online collection: open or closed, and who is waiting for work.
#[derive(Debug, Default)]
pub struct Collection {
    open: bool,
    min_policy_version: u64,
    budget_transitions: u64,
    /// Actor id → policy version it held when it asked.
    askers: BTreeMap<u64, u64>,
}

impl Collection {
    /// Opens collection: episodes need policy `min_policy_version`; none is generated once
    /// `budget_transitions` training transitions are committed.
    pub fn open(&mut self, min_policy_version: u64, budget_transitions: u64) {
        self.open = true;
        self.min_policy_version = min_policy_version;
        self.budget_transitions = budget_transitions;
    }

    /// Stops generating training work (askers are kept for the next opening).
    pub fn close(&mut self) {
        self.open = false;
    }

    /// Records that `actor_id`, holding `policy_version`, found no work.
    pub fn asked(&mut self, actor_id: u64, policy_version: u64) {
        self.askers.insert(actor_id, policy_version);
    }

    /// Forgets an actor that left.
    pub fn forget(&mut self, actor_id: u64) {
        self.askers.remove(&actor_id);
    }

    /// The training episodes to queue now, numbered from `*next_episode` (advanced past them).
    pub fn generate(
        &mut self,
        limiter: &RateLimiter,
        run_seed: u64,
        next_episode: &mut u64,
    ) -> Vec<WorkItem> {
        let mut items = Vec::new();
        if !self.open {
            return items;
        }
        while let Some((&actor_id, &held)) = self.askers.first_key_value() {
            if limiter.inserted() >= self.budget_transitions || !limiter.may_collect() {
                break;
            }
            self.askers.remove(&actor_id);
            if held < self.min_policy_version {
                // It asks again once it holds the weights.
                continue;
            }
            let seed = training_episode_seed(run_seed, *next_episode);
            *next_episode += 1;
            items.push(WorkItem::training(self.min_policy_version, seed));
        }
        items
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
        RateLimiter::new(&sac, &RateLimiterConfig { tolerance_updates })
    }

    #[test]
    fn one_episode_per_asker_that_can_take_it_while_open() {
        let limiter = limiter(1000);
        let mut collection = Collection::default();
        let mut next = 7;
        collection.asked(1, 3);
        assert!(
            collection.generate(&limiter, 5, &mut next).is_empty(),
            "closed"
        );
        collection.open(1, 100);
        collection.asked(2, 0);
        collection.asked(1, 3);
        let items = collection.generate(&limiter, 5, &mut next);
        assert_eq!(
            items,
            vec![WorkItem::training(1, training_episode_seed(5, 7))]
        );
        assert_eq!(next, 8);
        // Both askers were answered: actor 2 (no weights yet) gets nothing and is not kept.
        assert!(collection.generate(&limiter, 5, &mut next).is_empty());
    }

    #[test]
    fn askers_wait_while_the_budget_is_spent_or_the_learner_is_behind() {
        let limiter = limiter(0);
        let mut collection = Collection::default();
        let mut next = 0;
        collection.open(1, 10);
        collection.asked(1, 1);
        limiter.record_inserts(5);
        // Updates are due (the learner is behind by more than the tolerance of 0).
        assert!(!limiter.may_collect());
        assert!(collection.generate(&limiter, 0, &mut next).is_empty());
        while limiter.updates_due() > 0 {
            limiter.record_update();
        }
        assert_eq!(collection.generate(&limiter, 0, &mut next).len(), 1);
        collection.asked(1, 1);
        limiter.record_inserts(5);
        while limiter.updates_due() > 0 {
            limiter.record_update();
        }
        assert!(
            collection.generate(&limiter, 0, &mut next).is_empty(),
            "budget of 10 spent"
        );
        assert_eq!(next, 1);
    }
}
