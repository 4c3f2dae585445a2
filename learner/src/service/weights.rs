//! Policy-weight broadcast of one agent: the learner publishes each new version once; every
//! `WatchWeights` subscriber gets the newest version at once and then each later one (a slow
//! subscriber skips versions it was too slow to see rather than queueing them). A population run
//! has one broadcast per agent, and `WatchWeights` merges them.

use std::sync::Arc;

use common::proto::PolicyWeights;
use tokio::sync::watch;

/// The newest published weights of one agent, shared with every subscriber.
#[derive(Debug)]
pub struct WeightsBroadcast {
    sender: watch::Sender<Option<Arc<PolicyWeights>>>,
    agent: u32,
    agents: u32,
}

impl WeightsBroadcast {
    /// Nothing published yet, for agent `agent` of a population of `agents`.
    pub fn new(agent: u32, agents: u32) -> Self {
        Self {
            sender: watch::channel(None).0,
            agent,
            agents,
        }
    }

    /// Publishes a version (in the `common::policy` weight-file format).
    pub fn publish(&self, version: u64, learner_step: u64, weights: Vec<u8>) {
        let message = PolicyWeights {
            version,
            learner_step,
            weights,
            agent: self.agent,
            agents: self.agents,
        };
        self.sender.send_replace(Some(Arc::new(message)));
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
}
