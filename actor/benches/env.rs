//! Speed of the environment and the gains of the LUT and expert controllers.
//!
//! * `env_step/greedy`, `env_step/policy`: one environment step (agent + baseline farm, two 5 s
//!   sub-steps each) of the paper's 2×2 farm in a full-size Mann box (4096 × 128 × 32) at 10 m/s,
//!   270°, with the action from the greedy controller or from a 24–256–256–4 policy MLP. Criterion's
//!   throughput is env steps per second on one thread, i.e. per CPU-second; the figure is also
//!   printed as `env steps per CPU-second`.
//! * Before the timings, a table of mean % gains versus the (local) baseline farm of the LUT and the
//!   expert on a few evaluation-grid cases (3600 s each, evaluation box 0).
//!
//! Run with `cargo bench -p actor --bench env`.

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use actor::env::controllers::{
    Controller, ExpertController, Greedy, LutController, PolicyController,
};
use actor::env::controllers::{EpisodeStart, SerialRefineSetpoints};
use actor::env::runner::run_episode;
use actor::env::{BoxRef, Conditions, EpisodeLength, MannSource, WindFarmEnv};
use actor::physics::dwm::DwmConfig;
use actor::physics::lut::{Axis, LutGrid, YawLut};
use actor::physics::optimize;
use actor::physics::progress::Silent;
use common::env_config::EnvConfig;
use common::policy::{MlpPolicy, NamedTensor};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Evaluation-grid cases of the gain table: (U m/s, wd degrees).
const GAIN_CASES: [(f64, f64); 4] = [(8.0, 270.0), (10.0, 275.0), (12.0, 265.0), (13.0, 280.0)];

fn mann_env() -> WindFarmEnv {
    let source = Arc::new(MannSource::new(1, [4096, 128, 32], None));
    WindFarmEnv::new(EnvConfig::default(), DwmConfig::default(), source).expect("paper env")
}

fn case(ws_ms: f64, wd_deg: f64, length: EpisodeLength) -> Conditions {
    Conditions {
        ws_ms,
        wd_deg,
        ti: 0.05,
        box_ref: BoxRef::Evaluation(0),
        initial_yaw_deg: vec![0.0; 4],
        length,
    }
}

/// A policy with the SAC policy network's layout and random weights.
fn random_policy(config: &EnvConfig) -> PolicyController {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut t = |name: &str, shape: &[usize], scale: f32| NamedTensor {
        name: name.into(),
        shape: shape.to_vec(),
        data: (0..shape.iter().product::<usize>())
            .map(|_| scale * (rng.gen::<f32>() - 0.5))
            .collect(),
    };
    let (obs, act, h) = (config.observation_dim(), config.action_dim(), 256);
    let tensors = [
        t("hidden.0.weight", &[h, obs], 0.4),
        t("hidden.0.bias", &[h], 0.1),
        t("hidden.1.weight", &[h, h], 0.1),
        t("hidden.1.bias", &[h], 0.1),
        t("mean.weight", &[act, h], 0.1),
        t("mean.bias", &[act], 0.1),
        t("log_std.weight", &[act, h], 0.1),
        t("log_std.bias", &[act], 0.1),
        NamedTensor {
            name: "log_std_bounds".into(),
            shape: vec![2],
            data: vec![-5.0, 2.0],
        },
    ];
    let policy = MlpPolicy::from_tensors(&tensors).expect("valid tensors");
    PolicyController::new(policy, true, config).expect("matching dims")
}

fn print_gain_table(env: &mut WindFarmEnv) {
    println!("| U [m/s] | wd [deg] | LUT gain [%] | expert gain [%] |");
    println!("|---|---|---|---|");
    for (ws, wd) in GAIN_CASES {
        let grid = LutGrid {
            ws_ms: Axis {
                start: ws - 3.0,
                step: 1.0,
                count: 7,
            },
            wd_deg: Axis {
                start: wd - 15.0,
                step: 1.0,
                count: 31,
            },
            ti: 0.05,
        };
        let expert = optimize::SteadyExpert::default();
        let table = YawLut::build(grid, env.layout(), env.turbine(), &expert, &Silent);
        let mut lut = LutController::new(Arc::new(table), 0.05, 0.05);
        let mut exp = ExpertController::new(Arc::new(SerialRefineSetpoints {
            expert,
            layout: env.layout().clone(),
            turbine: env.turbine().clone(),
        }));
        let c = case(ws, wd, EpisodeLength::Seconds(3600.0));
        let mut gain = |controller: &mut dyn Controller| {
            run_episode(env, controller, 0, &c, |_, _, _| {})
                .expect("episode")
                .gain_pct
        };
        println!(
            "| {ws} | {wd} | {:.2} | {:.2} |",
            gain(&mut lut),
            gain(&mut exp)
        );
    }
}

fn env_steps(c: &mut Criterion) {
    let mut env = mann_env();
    print_gain_table(&mut env);
    let conditions = case(10.0, 270.0, EpisodeLength::Seconds(1e9));
    let config = env.config().clone();
    let controllers: [Box<dyn Controller>; 2] =
        [Box::new(Greedy), Box::new(random_policy(&config))];
    let mut group = c.benchmark_group("env_step");
    group
        .throughput(Throughput::Elements(1))
        .measurement_time(Duration::from_secs(5));
    for mut controller in controllers {
        let name = controller.kind().name();
        env.reset(0, &conditions).expect("reset");
        controller
            .begin_episode(&EpisodeStart {
                config: &config,
                layout: &env.layout().clone(),
                conditions: &conditions,
                seed: 0,
            })
            .expect("begin");
        let mut action = vec![0.0f32; 4];
        let mut step = |env: &mut WindFarmEnv| {
            controller.act(&env.measurements(), &mut action);
            black_box(env.step(&action).expect("step"));
        };
        let start = Instant::now();
        let n = 500;
        (0..n).for_each(|_| step(&mut env));
        let per_s = n as f64 / start.elapsed().as_secs_f64();
        println!("{name}: {per_s:.0} env steps per CPU-second (one thread, {n} steps)");
        group.bench_function(name, |b| b.iter(|| step(&mut env)));
    }
    group.finish();
}

criterion_group!(benches, env_steps);
criterion_main!(benches);
