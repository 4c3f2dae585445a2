//! Registered actors: who they are, what they can do, when they were last heard from.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use common::proto::Capabilities;

/// One registered actor.
#[derive(Debug, Clone)]
pub struct ActorInfo {
    /// The name it gave.
    pub name: String,
    /// What it can do.
    pub capabilities: Capabilities,
    /// Last call received from it.
    pub last_seen: Instant,
}

/// Actor ids and their details.
#[derive(Debug, Default)]
pub struct Registry {
    actors: HashMap<u64, ActorInfo>,
    next_id: u64,
}

impl Registry {
    /// Adds an actor and returns its new id (ids start at 1 and are never reused).
    pub fn register(&mut self, name: String, capabilities: Capabilities, now: Instant) -> u64 {
        self.next_id += 1;
        self.actors.insert(
            self.next_id,
            ActorInfo {
                name,
                capabilities,
                last_seen: now,
            },
        );
        self.next_id
    }

    /// Marks an actor as alive; `None` if the id is unknown (never registered or timed out).
    pub fn touch(&mut self, actor_id: u64, now: Instant) -> Option<&mut ActorInfo> {
        let info = self.actors.get_mut(&actor_id)?;
        info.last_seen = now;
        Some(info)
    }

    /// Forgets an actor.
    pub fn remove(&mut self, actor_id: u64) {
        self.actors.remove(&actor_id);
    }

    /// Forgets actors silent for longer than `timeout`; returns their ids.
    pub fn drop_silent(&mut self, now: Instant, timeout: Duration) -> Vec<u64> {
        let silent: Vec<u64> = self
            .actors
            .iter()
            .filter(|(_, a)| now.duration_since(a.last_seen) > timeout)
            .map(|(id, _)| *id)
            .collect();
        for id in &silent {
            self.actors.remove(id);
        }
        silent
    }

    /// When the first actor will count as silent under `timeout`, unless heard from before.
    pub fn next_silence(&self, timeout: Duration) -> Option<Instant> {
        self.actors.values().map(|a| a.last_seen + timeout).min()
    }

    /// Number of registered actors.
    pub fn len(&self) -> usize {
        self.actors.len()
    }

    /// Whether no actor is registered.
    pub fn is_empty(&self) -> bool {
        self.actors.is_empty()
    }
}
