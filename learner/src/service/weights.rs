//! Policy-weight broadcast of one agent: the learner publishes each new version once; every
//! `WatchWeights` subscriber gets the newest version at once and then each later one (a slow
//! subscriber skips versions it was too slow to see rather than queueing them). A population run
//! has one broadcast per agent, and `WatchWeights` merges them.
//!
//! The broadcast also keeps the newest few versions it published (one unless told otherwise,
//! [`WeightsBroadcast::keep_versions`]), which `GetWeights` serves: a deterministic run hands out
//! training episodes that must run an exact, possibly older version (docs/runtime.md,
//! "Deterministic mode").

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use common::proto::PolicyWeights;
use tokio::sync::watch;

/// The newest published weights of one agent, shared with every subscriber, and the few versions
/// before it that are kept for `GetWeights`.
#[derive(Debug)]
pub struct WeightsBroadcast {
    sender: watch::Sender<Option<Arc<PolicyWeights>>>,
    agent: u32,
    agents: u32,
    /// Version → weights, the newest `keep` versions published.
    kept: Mutex<BTreeMap<u64, Arc<PolicyWeights>>>,
    keep: AtomicUsize,
}

impl WeightsBroadcast {
    /// Nothing published yet, for agent `agent` of a population of `agents`; keeps one version.
    pub fn new(agent: u32, agents: u32) -> Self {
        Self {
            sender: watch::channel(None).0,
            agent,
            agents,
            kept: Mutex::new(BTreeMap::new()),
            keep: AtomicUsize::new(1),
        }
    }

    /// Keeps the newest `count` published versions (at least 1) for [`WeightsBroadcast::version_of`].
    pub fn keep_versions(&self, count: usize) {
        self.keep.store(count.max(1), Ordering::Relaxed);
        self.prune();
    }

    /// Publishes a version (in the `common::policy` weight-file format) to the subscribers.
    pub fn publish(&self, version: u64, learner_step: u64, weights: Vec<u8>) {
        let message = Arc::new(self.message(version, learner_step, weights));
        self.keep_message(message.clone());
        self.sender.send_replace(Some(message));
    }

    /// Keeps a version for `GetWeights` without broadcasting it: an older version a resumed
    /// deterministic run still owes to episodes that must run it.
    pub fn keep_older(&self, version: u64, learner_step: u64, weights: Vec<u8>) {
        self.keep_message(Arc::new(self.message(version, learner_step, weights)));
    }

    /// The kept version `version`, if it is kept.
    pub fn version_of(&self, version: u64) -> Option<Arc<PolicyWeights>> {
        self.kept().get(&version).cloned()
    }

    /// The kept versions from `oldest` on, oldest first.
    pub fn kept_from(&self, oldest: u64) -> Vec<Arc<PolicyWeights>> {
        self.kept()
            .range(oldest..)
            .map(|(_, w)| w.clone())
            .collect()
    }

    /// The newest version, if any.
    pub fn current(&self) -> Option<Arc<PolicyWeights>> {
        self.sender.borrow().clone()
    }

    /// The newest version number (0 = none).
    pub fn version(&self) -> u64 {
        self.current().map_or(0, |w| w.version)
    }

    /// A receiver that sees the current value first, then every change.
    pub fn subscribe(&self) -> watch::Receiver<Option<Arc<PolicyWeights>>> {
        self.sender.subscribe()
    }

    fn message(&self, version: u64, learner_step: u64, weights: Vec<u8>) -> PolicyWeights {
        PolicyWeights {
            version,
            learner_step,
            weights,
            agent: self.agent,
            agents: self.agents,
        }
    }

    fn kept(&self) -> std::sync::MutexGuard<'_, BTreeMap<u64, Arc<PolicyWeights>>> {
        self.kept.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn keep_message(&self, message: Arc<PolicyWeights>) {
        self.kept().insert(message.version, message);
        self.prune();
    }

    fn prune(&self) {
        let keep = self.keep.load(Ordering::Relaxed);
        let mut kept = self.kept();
        while kept.len() > keep {
            kept.pop_first();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_newest_versions_are_kept_and_older_ones_can_be_restored() {
        let broadcast = WeightsBroadcast::new(0, 1);
        broadcast.publish(1, 0, vec![1]);
        broadcast.publish(2, 10, vec![2]);
        assert!(broadcast.version_of(1).is_none(), "one version by default");
        broadcast.keep_versions(3);
        broadcast.keep_older(1, 0, vec![1]);
        broadcast.publish(3, 20, vec![3]);
        assert_eq!(broadcast.version(), 3);
        assert_eq!(broadcast.version_of(1).unwrap().weights, vec![1]);
        let kept: Vec<u64> = broadcast.kept_from(2).iter().map(|w| w.version).collect();
        assert_eq!(kept, vec![2, 3]);
        broadcast.publish(4, 30, vec![4]);
        assert!(broadcast.version_of(1).is_none(), "pruned past three");
        assert_eq!(broadcast.current().unwrap().learner_step, 30);
    }
}
