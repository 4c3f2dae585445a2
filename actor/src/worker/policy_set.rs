//! The policies an actor holds: the newest broadcast network of every agent the learner trains
//! (one, unless it trains a population), the version it claims to hold when it asks for work, and
//! the last few versions it saw, for training tasks that name an exact version (deterministic
//! runs, docs/runtime.md "Deterministic mode").

use std::collections::BTreeMap;
use std::sync::{Arc, RwLock};

use common::policy::MlpPolicy;

/// Versions kept per agent besides the newest, for tasks that name an exact version.
const RECENT_VERSIONS: usize = 16;

/// The newest policy of every agent the learner trains (one, unless it trains a population), as
/// the weight broadcast delivered them, and the most recent versions of each.
#[derive(Debug, Default)]
pub struct PolicySet {
    /// Agents the learner trains (from `PolicyWeights.agents`; 1 until weights arrive).
    agents: u32,
    /// Agent → newest version and network.
    held: BTreeMap<u32, (u64, MlpPolicy)>,
    /// (agent, version) → network: the last [`RECENT_VERSIONS`] versions of each agent seen.
    recent: BTreeMap<(u32, u64), MlpPolicy>,
}

impl PolicySet {
    /// Keeps `network` as `agent`'s newest, version `version`, of a population of `agents`.
    pub fn insert(&mut self, agents: u32, agent: u32, version: u64, network: MlpPolicy) {
        self.agents = agents.max(1);
        self.remember(agent, version, network.clone());
        self.held.insert(agent, (version, network));
    }

    /// Keeps `network` as version `version` of `agent` without making it the newest (a version
    /// fetched for a task that names it).
    pub fn remember(&mut self, agent: u32, version: u64, network: MlpPolicy) {
        self.recent.insert((agent, version), network);
        let of_agent: Vec<(u32, u64)> = self
            .recent
            .range((agent, 0)..=(agent, u64::MAX))
            .map(|(k, _)| *k)
            .collect();
        for key in of_agent
            .iter()
            .take(of_agent.len().saturating_sub(RECENT_VERSIONS))
        {
            self.recent.remove(key);
        }
    }

    /// The newest policy of `agent`, if it has arrived.
    pub fn get(&self, agent: u32) -> Option<&(u64, MlpPolicy)> {
        self.held.get(&agent)
    }

    /// Version `version` of `agent`'s policy, if it is among the recent ones.
    pub fn exact(&self, agent: u32, version: u64) -> Option<&MlpPolicy> {
        self.recent.get(&(agent, version))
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

    #[test]
    fn recent_versions_are_kept_per_agent_up_to_a_bound() {
        let mut set = PolicySet::default();
        for version in 1..=(RECENT_VERSIONS as u64 + 2) {
            set.insert(2, 0, version, network());
        }
        set.remember(1, 7, network());
        assert!(
            set.exact(0, 1).is_none() && set.exact(0, 2).is_none(),
            "the oldest dropped"
        );
        assert!(set.exact(0, 3).is_some());
        assert!(
            set.exact(1, 7).is_some(),
            "another agent's versions are their own"
        );
        assert_eq!(
            set.get(0).map(|(v, _)| *v),
            Some(RECENT_VERSIONS as u64 + 2)
        );
        assert!(
            set.get(1).is_none(),
            "a remembered version is not the newest"
        );
    }
}
