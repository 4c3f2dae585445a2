//! The policies an actor holds: the newest broadcast network of every agent the learner trains
//! (one, unless it trains a population), and the version it claims to hold when it asks for work.

use std::sync::{Arc, RwLock};

use common::policy::MlpPolicy;

/// The newest policy of every agent the learner trains (one, unless it trains a population), as
/// the weight broadcast delivered them.
#[derive(Debug, Default)]
pub struct PolicySet {
    /// Agents the learner trains (from `PolicyWeights.agents`; 1 until weights arrive).
    agents: u32,
    /// Agent → newest version and network.
    held: std::collections::BTreeMap<u32, (u64, MlpPolicy)>,
}

impl PolicySet {
    /// Keeps `network` as `agent`'s newest, version `version`, of a population of `agents`.
    pub fn insert(&mut self, agents: u32, agent: u32, version: u64, network: MlpPolicy) {
        self.agents = agents.max(1);
        self.held.insert(agent, (version, network));
    }

    /// The newest policy of `agent`, if it has arrived.
    pub fn get(&self, agent: u32) -> Option<&(u64, MlpPolicy)> {
        self.held.get(&agent)
    }

    /// What `NextTask` claims to hold: the lowest of the agents' newest versions, 0 until the
    /// policy of every agent has arrived.
    pub fn held_version(&self) -> u64 {
        let all = (0..self.agents.max(1)).map(|a| self.held.get(&a).map(|(v, _)| *v));
        all.map(|v| v.unwrap_or(0)).min().unwrap_or(0)
    }
}

/// The newest policies the actor holds, shared by its environments and the weight follower.
pub type SharedPolicy = Arc<RwLock<PolicySet>>;

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1 → 1 → 1 policy (its values do not matter here).
    fn network() -> MlpPolicy {
        let t = |name: &str, shape: Vec<usize>, data: Vec<f32>| common::policy::NamedTensor {
            name: name.into(),
            shape,
            data,
        };
        MlpPolicy::from_tensors(&[
            t("hidden.0.weight", vec![1, 1], vec![1.0]),
            t("hidden.0.bias", vec![1], vec![0.0]),
            t("mean.weight", vec![1, 1], vec![1.0]),
            t("mean.bias", vec![1], vec![0.0]),
            t("log_std.weight", vec![1, 1], vec![0.0]),
            t("log_std.bias", vec![1], vec![0.0]),
            t("log_std_bounds", vec![2], vec![-20.0, 2.0]),
        ])
        .unwrap()
    }

    #[test]
    fn a_population_counts_as_held_once_every_agent_has_arrived() {
        let mut set = PolicySet::default();
        assert_eq!(set.held_version(), 0);
        set.insert(1, 0, 3, network());
        assert_eq!(set.held_version(), 3, "a single agent");
        let mut set = PolicySet::default();
        set.insert(2, 1, 4, network());
        assert_eq!(set.held_version(), 0, "agent 0 still missing");
        set.insert(2, 0, 2, network());
        assert_eq!(set.held_version(), 2, "the lowest agent's newest");
        assert_eq!(set.get(1).map(|(v, _)| *v), Some(4));
    }
}
