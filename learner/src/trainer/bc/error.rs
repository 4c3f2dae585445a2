//! What can stop behaviour-cloning pretraining before it starts.

/// Why the demonstrations cannot pretrain this agent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BcError {
    /// The demonstrations were recorded for other observation or action sizes.
    #[error(
        "demonstrations have obs/act dims {demo_obs}/{demo_act}, the agent {agent_obs}/{agent_act}"
    )]
    Dims {
        /// Observation size of the demonstrations.
        demo_obs: usize,
        /// Action size of the demonstrations.
        demo_act: usize,
        /// Observation size of the agent.
        agent_obs: usize,
        /// Action size of the agent.
        agent_act: usize,
    },
    /// Too few steps to split into training and validation.
    #[error("pretraining needs at least 2 demonstration steps, got {0}")]
    TooFewSteps(usize),
    /// The discounted expert returns hold a NaN or an infinity.
    #[error("expert returns are not finite")]
    NonFiniteReturns,
}
