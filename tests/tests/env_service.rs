//! `actor serve-env` over gRPC from Rust clients: several clients stepping their own environments at
//! once, the `--envs` limit, closed and unknown ids, the protocol version, and a batch refused as a
//! whole (nothing stepped).

use std::time::Duration;

use common::proto::environment_client::EnvironmentClient;
use common::proto::{
    CloseRequest, CreateRequest, EnvReset, InfoRequest, ResetOptions, ResetRequest, StepRequest,
};
use integration_tests::{test_config, ServiceProcess};
use tonic::transport::Channel;
use tonic::Code;

const CLIENTS: usize = 4;
const STEPS: usize = 15;

async fn client(service: &ServiceProcess) -> EnvironmentClient<Channel> {
    EnvironmentClient::connect(service.endpoint())
        .await
        .expect("connect to serve-env")
}

fn create_request(count: u32) -> CreateRequest {
    CreateRequest {
        env_config_toml: std::fs::read_to_string(test_config("gym_env")).expect("gym_env.toml"),
        count,
        protocol_version: 1,
    }
}

fn reset_request(env_ids: &[u64]) -> ResetRequest {
    ResetRequest {
        resets: env_ids
            .iter()
            .map(|&env_id| EnvReset {
                env_id,
                seed: env_id,
                options: Some(ResetOptions {
                    duration_s: Some(10.0 * STEPS as f64),
                    ..ResetOptions::default()
                }),
            })
            .collect(),
    }
}

fn step_request(env_ids: &[u64], action: f32) -> StepRequest {
    StepRequest {
        env_ids: env_ids.to_vec(),
        action_dim: 4,
        actions: vec![action; 4 * env_ids.len()],
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn several_clients_step_their_environments_at_once() {
    let service = ServiceProcess::start_env_service(&["--envs", "8"], &[]);
    let mut workers = Vec::new();
    for k in 0..CLIENTS {
        let mut c = client(&service).await;
        workers.push(tokio::spawn(async move {
            let env_ids = c
                .create(create_request(2))
                .await
                .unwrap()
                .into_inner()
                .env_ids;
            c.reset(reset_request(&env_ids)).await.unwrap();
            let mut last = None;
            for _ in 0..STEPS {
                last = Some(
                    c.step(step_request(&env_ids, 0.1 * k as f32))
                        .await
                        .unwrap()
                        .into_inner(),
                );
            }
            let last = last.expect("stepped");
            assert_eq!(
                last.truncated,
                vec![true, true],
                "{STEPS} steps end the episode"
            );
            assert_eq!(last.observations.len(), 2 * last.observation_dim as usize);
            assert!(last
                .infos
                .iter()
                .all(|i| i.step as usize == STEPS && i.baseline_power_w > 0.0));
            c.close(CloseRequest { env_ids }).await.unwrap();
        }));
    }
    for worker in workers {
        tokio::time::timeout(Duration::from_secs(120), worker)
            .await
            .expect("a client got stuck")
            .expect("a client failed");
    }
    let info = client(&service)
        .await
        .info(InfoRequest {})
        .await
        .unwrap()
        .into_inner();
    assert_eq!((info.environments_open, info.max_environments), (0, 8));
}

#[tokio::test]
async fn limits_ids_and_versions_are_enforced_with_clear_statuses() {
    let service = ServiceProcess::start_env_service(&["--envs", "3"], &[]);
    let mut c = client(&service).await;
    let env_ids = c
        .create(create_request(3))
        .await
        .unwrap()
        .into_inner()
        .env_ids;
    let full = c.create(create_request(1)).await.unwrap_err();
    assert_eq!(full.code(), Code::ResourceExhausted, "{full:?}");
    assert!(
        full.message().contains("at most 3 environments"),
        "{}",
        full.message()
    );

    let old = c
        .create(CreateRequest {
            protocol_version: 0,
            ..create_request(1)
        })
        .await
        .unwrap_err();
    assert_eq!(old.code(), Code::FailedPrecondition);
    assert!(
        old.message().contains("protocol_version is 0"),
        "{}",
        old.message()
    );

    let before_reset = c.step(step_request(&env_ids[..1], 0.0)).await.unwrap_err();
    assert_eq!(before_reset.code(), Code::FailedPrecondition);
    assert!(before_reset.message().contains("call Reset first"));

    // One environment not yet reset refuses the whole batch: the other is not stepped.
    c.reset(reset_request(&env_ids[..1])).await.unwrap();
    let mixed = c.step(step_request(&env_ids[..2], 0.0)).await.unwrap_err();
    assert_eq!(mixed.code(), Code::FailedPrecondition, "{mixed:?}");
    let alone = c
        .step(step_request(&env_ids[..1], 0.0))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(alone.infos[0].step, 1, "the refused batch stepped nothing");

    let twice = c
        .step(step_request(&[env_ids[0], env_ids[0]], 0.0))
        .await
        .unwrap_err();
    assert_eq!(twice.code(), Code::InvalidArgument);
    assert!(
        twice.message().contains("listed twice"),
        "{}",
        twice.message()
    );

    c.close(CloseRequest {
        env_ids: env_ids.clone(),
    })
    .await
    .unwrap();
    let closed = c.step(step_request(&env_ids[..1], 0.0)).await.unwrap_err();
    assert_eq!(closed.code(), Code::NotFound);
    assert!(closed
        .message()
        .contains(&format!("environment {} is not open", env_ids[0])));
    let again = c.close(CloseRequest { env_ids }).await.unwrap_err();
    assert_eq!(again.code(), Code::NotFound);
}
