//! Remote inference (`Act`) for simulators that do not run the policy network themselves.
//!
//! It uses the same plain-Rust forward pass as the actors (`common::policy`), on the newest
//! broadcast weights, so that a remote simulator and a local actor act identically for the same
//! weights. The decoded network is cached per agent and version.

use std::collections::HashMap;
use std::sync::Mutex;

use common::policy::{decode_weights, MlpPolicy};
use common::proto::{ActRequest, PolicyWeights};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tonic::Status;

/// Decoded policy of each agent's newest version, plus the RNG for sampled actions.
pub struct RemotePolicy {
    cached: Mutex<HashMap<u32, (u64, MlpPolicy)>>,
    rng: Mutex<ChaCha8Rng>,
}

impl Default for RemotePolicy {
    fn default() -> Self {
        Self {
            cached: Mutex::new(HashMap::new()),
            rng: Mutex::new(ChaCha8Rng::seed_from_u64(0x0041_4354)),
        }
    }
}

impl RemotePolicy {
    /// Actions for every observation of a (validated) request; returns the version used, the
    /// action length and the flat actions.
    pub fn act(
        &self,
        weights: &PolicyWeights,
        request: &ActRequest,
    ) -> Result<(u64, u32, Vec<f32>), Status> {
        let mut cached = self.cached.lock().unwrap_or_else(|e| e.into_inner());
        if cached.get(&weights.agent).map(|(v, _)| *v) != Some(weights.version) {
            let tensors = decode_weights(&weights.weights, "broadcast weights")
                .map_err(|e| Status::internal(e.to_string()))?;
            let policy =
                MlpPolicy::from_tensors(&tensors).map_err(|e| Status::internal(e.to_string()))?;
            cached.insert(weights.agent, (weights.version, policy));
        }
        let (_, policy) = cached.get_mut(&weights.agent).expect("cached above");
        let obs_dim = request.observation_dim as usize;
        if policy.obs_dim() != obs_dim {
            return Err(Status::failed_precondition(format!(
                "the policy takes {} observation values, the request has {obs_dim}",
                policy.obs_dim()
            )));
        }
        let mut actions = Vec::with_capacity(request.count as usize * policy.act_dim());
        let mut rng = self.rng.lock().unwrap_or_else(|e| e.into_inner());
        for observation in request.observations.chunks_exact(obs_dim) {
            let action = if request.deterministic {
                policy.act_deterministic(observation)
            } else {
                policy.act_stochastic(observation, &mut *rng)
            };
            actions.extend_from_slice(action);
        }
        Ok((weights.version, policy.act_dim() as u32, actions))
    }
}
