//! The deterministic mode's episode schedule (`[schedule] deterministic = true`; docs/runtime.md,
//! "Deterministic mode"): which training episode is handed out next, with which policy version,
//! and the committed episodes that wait for their turn to enter the replay buffers.
//!
//! Training episodes come in *rounds*: round `r` is episode `r` of every agent still collecting
//! (of the one agent, in a single-agent run). With `W = episodes_in_flight`:
//! * round `r` runs policy version `v(r) = v₀ + max(0, r + 1 − W)`: the pretrained policy
//!   (version `v₀`: 1, or `1 + K` after K DAgger rounds, which publish versions 1 to K) for the
//!   first `W` rounds, then the policy published after round `r − W`'s updates (the
//!   orchestrator publishes version `v₀ + 1 + j` after round `j`). A round is handed out
//!   only once its version is published, so at most `W` rounds are out at once;
//! * a committed episode waits here until every earlier round has entered the buffers; then its
//!   round is taken in agent order, and the orchestrator runs the updates due before the next.
//!
//! Nothing here depends on which actor ran what, or when: the order of the buffers, the updates and
//! the versions are functions of the episode numbers alone.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use crate::service::state::CompletedEpisode;
use crate::service::task_board::{AgentTag, WorkItem};
use crate::trainer::seeds::training_episode_seed;

/// Rounds handed out, rounds taken, and the committed episodes in between.
#[derive(Debug)]
pub struct EpisodeSchedule {
    /// `W`: rounds that may be out at once.
    in_flight: u64,
    /// Rounds whose episodes are in the replay buffers.
    taken: u64,
    /// The next episode to hand out: its round and agent.
    cursor: (u64, usize),
    /// Per agent: committed episodes of rounds not yet taken, by round.
    waiting: Vec<BTreeMap<u64, Box<CompletedEpisode>>>,
    /// (agent, episode seed) → round, of the episodes handed out and not yet taken.
    rounds_of: HashMap<(u32, u64), u64>,
    /// Actors that found no work.
    askers: BTreeSet<u64>,
    /// `v₀`: the version of the pretrained policy, which the first `W` rounds run.
    first_version: u64,
}

impl EpisodeSchedule {
    /// The schedule of `agents` agents with `in_flight` rounds out at once, `taken` rounds
    /// already in the buffers (a resumed run's).
    pub fn new(in_flight: u64, agents: usize, taken: u64) -> Self {
        Self {
            in_flight: in_flight.max(1),
            taken,
            cursor: (taken, 0),
            waiting: (0..agents).map(|_| BTreeMap::new()).collect(),
            rounds_of: HashMap::new(),
            askers: BTreeSet::new(),
            first_version: 1,
        }
    }

    /// The same schedule with the pretrained policy published as `version` (1 + the DAgger
    /// rounds of pretraining) instead of 1.
    pub fn from_version(mut self, version: u64) -> Self {
        self.first_version = version.max(1);
        self
    }

    /// Rounds in the replay buffers.
    pub fn taken(&self) -> u64 {
        self.taken
    }

    /// The policy version round `round` runs.
    pub fn version_of(&self, round: u64) -> u64 {
        self.first_version + (round + 1).saturating_sub(self.in_flight)
    }

    /// The oldest version a round not yet taken may still need (what a checkpoint keeps).
    pub fn oldest_needed_version(&self) -> u64 {
        self.version_of(self.taken)
    }

    /// Records that `actor_id` found no work.
    pub fn asked(&mut self, actor_id: u64) {
        self.askers.insert(actor_id);
    }

    /// Forgets an actor that left.
    pub fn forget(&mut self, actor_id: u64) {
        self.askers.remove(&actor_id);
    }

    /// The episodes to queue now, one per asker, in round and agent order, as long as their
    /// version is published (`published` is the newest version) and their agent collects
    /// (`collecting[p]`, with `tags[p]` for its work items).
    pub fn generate(
        &mut self,
        published: u64,
        collecting: &[bool],
        tags: &[AgentTag],
    ) -> Vec<WorkItem> {
        let mut items = Vec::new();
        if !collecting.contains(&true) {
            return items;
        }
        while !self.askers.is_empty() {
            let (round, agent) = self.cursor;
            if agent >= collecting.len() {
                self.cursor = (round + 1, 0);
                continue;
            }
            let version = self.version_of(round);
            if version > published {
                break;
            }
            self.cursor.1 += 1;
            if !collecting[agent] {
                continue;
            }
            self.askers.pop_first();
            let tag = tags[agent];
            let seed = training_episode_seed(tag.run_seed, round);
            self.rounds_of.insert((tag.index, seed), round);
            items.push(WorkItem::scheduled_training(tag, version, seed));
        }
        items
    }

    /// Keeps a committed training episode until its round is taken; an episode of a round
    /// taken already, or one this schedule did not hand out, is dropped (returns false).
    pub fn hold(&mut self, episode: Box<CompletedEpisode>) -> bool {
        let item = &episode.task.item;
        let key = (item.agent.index, item.episode_seed);
        let Some(&round) = self.rounds_of.get(&key) else {
            return false;
        };
        let Some(waiting) = self.waiting.get_mut(item.agent.index as usize) else {
            return false;
        };
        waiting.insert(round, episode);
        true
    }

    /// Whether the next round's episode of every collecting agent has committed.
    pub fn round_ready(&self, collecting: &[bool]) -> bool {
        let round = self.taken;
        collecting
            .iter()
            .zip(&self.waiting)
            .all(|(&collects, waiting)| !collects || waiting.contains_key(&round))
    }

    /// Takes the next round (call when [`EpisodeSchedule::round_ready`]): each collecting agent's
    /// episode, in agent order, with the round's number.
    pub fn take_round(
        &mut self,
        collecting: &[bool],
    ) -> (u64, Vec<(usize, Box<CompletedEpisode>)>) {
        let round = self.taken;
        let mut episodes = Vec::new();
        for (index, waiting) in self.waiting.iter_mut().enumerate() {
            let episode = waiting.remove(&round);
            if let (true, Some(episode)) = (collecting[index], episode) {
                episodes.push((index, episode));
            }
        }
        self.taken += 1;
        self.rounds_of.retain(|_, r| *r >= self.taken);
        (round, episodes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::task_board::CompletedTask;
    use common::proto::{task, EpisodeReport};
    use common::transitions::Transitions;

    fn tags(n: u32) -> Vec<AgentTag> {
        (0..n)
            .map(|index| AgentTag {
                index,
                run_seed: 10 + u64::from(index),
            })
            .collect()
    }

    fn committed(item: &WorkItem) -> Box<CompletedEpisode> {
        Box::new(CompletedEpisode {
            task: CompletedTask {
                task_id: 1,
                actor_id: 1,
                item: item.clone(),
                transitions: Transitions::with_capacity(1, 1, 0),
                batch_versions: Vec::new(),
            },
            report: EpisodeReport::default(),
        })
    }

    fn version(item: &WorkItem) -> u64 {
        match &item.work {
            task::Work::CollectTraining(t) => t.policy_version,
            _ => panic!("not training"),
        }
    }

    #[test]
    fn rounds_run_the_version_published_w_rounds_before() {
        let schedule = EpisodeSchedule::new(2, 1, 0);
        let versions: Vec<u64> = (0..5).map(|r| schedule.version_of(r)).collect();
        assert_eq!(
            versions,
            vec![1, 1, 2, 3, 4],
            "round r after round r − 2's updates"
        );
        // One round at a time: round 3 runs the policy after round 2 (version 2 + 2).
        assert_eq!(EpisodeSchedule::new(1, 1, 0).version_of(3), 4, "serial");
        let after_dagger = EpisodeSchedule::new(2, 1, 0).from_version(4);
        let shifted: Vec<u64> = (0..5).map(|r| after_dagger.version_of(r)).collect();
        assert_eq!(
            shifted,
            [4, 4, 5, 6, 7],
            "three DAgger rounds published versions 1 to 3"
        );
    }

    #[test]
    fn at_most_w_rounds_are_out_before_the_next_version() {
        let mut schedule = EpisodeSchedule::new(2, 1, 0);
        for actor in 1..=5 {
            schedule.asked(actor);
        }
        let items = schedule.generate(1, &[true], &tags(1));
        assert_eq!(items.len(), 2, "rounds 0 and 1 run version 1");
        assert_eq!(items[0].episode_seed, training_episode_seed(10, 0));
        assert!(items.iter().all(|i| version(i) == 1));
        let more = schedule.generate(2, &[true], &tags(1));
        assert_eq!(more.len(), 1, "round 2 needs version 2, round 3 version 3");
        assert_eq!(version(&more[0]), 2);
    }

    #[test]
    fn episodes_are_taken_in_round_order_whatever_order_they_commit_in() {
        let mut schedule = EpisodeSchedule::new(3, 2, 0);
        for actor in 1..=6 {
            schedule.asked(actor);
        }
        let items = schedule.generate(1, &[true, true], &tags(2));
        assert_eq!(items.len(), 6, "three rounds of two agents");
        let agents: Vec<u32> = items.iter().map(|i| i.agent.index).collect();
        assert_eq!(agents, vec![0, 1, 0, 1, 0, 1]);
        // Round 1 commits first: nothing is ready until round 0 is complete.
        assert!(schedule.hold(committed(&items[3])) && schedule.hold(committed(&items[2])));
        assert!(!schedule.round_ready(&[true, true]));
        schedule.hold(committed(&items[0]));
        assert!(
            !schedule.round_ready(&[true, true]),
            "agent 1's round 0 missing"
        );
        schedule.hold(committed(&items[1]));
        let (round, taken) = schedule.take_round(&[true, true]);
        assert_eq!(round, 0);
        assert_eq!(
            taken.iter().map(|(a, _)| *a).collect::<Vec<_>>(),
            vec![0, 1]
        );
        assert!(schedule.round_ready(&[true, true]));
        assert_eq!(schedule.take_round(&[true, true]).0, 1);
        assert!(
            !schedule.hold(committed(&items[0])),
            "a taken round's repeat is dropped"
        );
        assert_eq!(schedule.oldest_needed_version(), 1);
    }

    #[test]
    fn an_agent_that_stopped_collecting_is_skipped() {
        let mut schedule = EpisodeSchedule::new(1, 2, 4);
        schedule.asked(1);
        schedule.asked(2);
        let items = schedule.generate(5, &[false, true], &tags(2));
        assert_eq!(
            items.len(),
            1,
            "round 4 of agent 1 only; round 5 needs version 6"
        );
        assert_eq!(items[0].agent.index, 1);
        assert_eq!(items[0].episode_seed, training_episode_seed(11, 4));
        schedule.hold(committed(&items[0]));
        assert!(schedule.round_ready(&[false, true]));
        assert!(schedule.generate(5, &[false, false], &tags(2)).is_empty());
    }
}
