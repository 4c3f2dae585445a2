//! The harness of the service tests (`service.rs`, `service_weights.rs`): a learner service on a
//! loopback socket with a stand-in for the orchestrator, a client connected to it, and an actor's
//! registration.

use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::time::Duration;

use common::env_config::EnvConfig;
use common::proto::learner_client::LearnerClient;
use common::proto::{Capabilities, Controller, RegisterRequest};
use common::shutdown::Shutdown;
use learner::service::counters::RunCounters;
use learner::service::rate_limiter::RateLimiter;
use learner::service::state::{EventInbox, RunDescription, RunEvent, SharedState};
use learner::service::{Handle, ServiceOptions, PROTOCOL_VERSION};
use learner::trainer::sac::SacConfig;
use tonic::transport::Channel;

/// A running service, its shared state, the events it sent and a client connected to it.
pub struct Harness {
    /// The run's shared state, as the orchestrator holds it.
    pub state: Arc<SharedState>,
    /// Every event the service sent, in order (lease expiry is driven on the way).
    // Read by the task tests (`service.rs`); the weight tests' binary leaves it.
    #[allow(dead_code)]
    pub events: Receiver<RunEvent>,
    /// A client connected to the service.
    pub client: LearnerClient<Channel>,
    /// The running service; dropping it stops the server.
    _service: Handle,
}

/// Stands in for the orchestrator: waits on the inbox (which expires leases at their deadlines)
/// and passes every event on to the test.
fn relay_events(mut inbox: EventInbox) -> Receiver<RunEvent> {
    let (sender, events) = std::sync::mpsc::channel();
    std::thread::spawn(move || loop {
        let event = inbox.wait(None);
        if let Some(RunEvent::ShutdownRequested) = event {
            return;
        }
        if event.is_some_and(|e| sender.send(e).is_err()) {
            return;
        }
    });
    events
}

/// A service for one agent, whose leases last `lease`.
pub async fn start(lease: Duration) -> Harness {
    start_population(lease, 1).await
}

/// A service for a population of `agents` agents.
pub async fn start_population(lease: Duration, agents: usize) -> Harness {
    let env = EnvConfig::default();
    let run = RunDescription::new(&env, "test".into(), 7, lease);
    let limiters = (0..agents)
        .map(|_| {
            Arc::new(RateLimiter::new(
                SacConfig::default().update_schedule(),
                &Default::default(),
            ))
        })
        .collect();
    let (state, inbox) = SharedState::new(run, RunCounters::new(), limiters);
    let events = relay_events(inbox);
    let service =
        learner::service::start(state.clone(), ServiceOptions::loopback(), &Shutdown::new())
            .await
            .unwrap();
    let client = LearnerClient::connect(format!("http://{}", service.addr))
        .await
        .unwrap();
    Harness {
        state,
        events,
        client,
        _service: service,
    }
}

impl Drop for Harness {
    fn drop(&mut self) {
        self.state.send_event(RunEvent::ShutdownRequested);
    }
}

/// Registers an actor that collects expert episodes: its id and the observation and action
/// dimensions.
pub async fn register(client: &mut LearnerClient<Channel>) -> (u64, usize, usize) {
    let reply = client
        .register(RegisterRequest {
            actor_name: "test-actor".into(),
            protocol_version: PROTOCOL_VERSION,
            capabilities: Some(Capabilities {
                environments: 1,
                runs_policy: true,
                controller_kinds: vec![Controller::Greedy as i32],
                external_simulator: false,
                can_collect_expert: true,
            }),
        })
        .await
        .unwrap()
        .into_inner();
    (
        reply.actor_id,
        reply.observation_dim as usize,
        reply.action_dim as usize,
    )
}
