//! Controllers in the environment loop: the expert mapping, the LUT controller under steady inflow,
//! policy files (right and wrong dimensions), and DAgger's labelling rollouts.

use std::sync::Arc;

use actor::env::controllers::{
    Controller, ExpertController, LabellingController, LutController, PolicyController,
    YawSetpoints,
};
use actor::env::runner::run_episode;
use actor::env::{BoxRef, Conditions, EpisodeLength, UniformSource, WindFarmEnv};
use actor::physics::dwm::DwmConfig;
use actor::physics::lut::{Axis, LutGrid, YawLut};
use actor::physics::optimize;
use actor::physics::progress::Silent;
use common::env_config::EnvConfig;
use common::policy::{write_weights, NamedTensor};

fn uniform_env() -> WindFarmEnv {
    let dwm = DwmConfig {
        added_turbulence: false,
        ..DwmConfig::default()
    };
    WindFarmEnv::new(EnvConfig::default(), dwm, Arc::new(UniformSource)).unwrap()
}

fn steady(ws_ms: f64, wd_deg: f64, yaw: [f64; 4], passes: f64) -> Conditions {
    Conditions {
        ws_ms,
        wd_deg,
        ti: 0.05,
        box_ref: BoxRef::Uniform,
        initial_yaw_deg: yaw.to_vec(),
        length: EpisodeLength::FlowPasses(passes),
    }
}

/// Fixed set-points, recording the inflow they were asked for.
struct Fixed(Vec<f64>, std::sync::Mutex<Vec<(f64, f64, f64)>>);

impl YawSetpoints for Fixed {
    fn yaws_deg(&self, ws_ms: f64, wd_deg: f64, ti: f64) -> Vec<f64> {
        self.1.lock().unwrap().push((ws_ms, wd_deg, ti));
        self.0.clone()
    }
}

#[test]
fn expert_maps_the_yaw_error_to_clipped_actions_and_reaches_its_targets() {
    let mut env = uniform_env();
    let targets = vec![12.0, -7.0, 0.0, 3.3];
    let setpoints = Arc::new(Fixed(targets.clone(), Default::default()));
    let mut expert = ExpertController::new(setpoints.clone());
    let cond = steady(11.0, 268.0, [0.0, 0.0, 10.0, 2.3], 2.0);
    let mut actions = Vec::new();
    let mut last_yaw = Vec::new();
    run_episode(&mut env, &mut expert, 0, &cond, |_, action, step| {
        actions.push(action.to_vec());
        last_yaw = step.info.yaw_deg.clone();
    })
    .unwrap();
    // The true inflow, asked for once per episode.
    assert_eq!(*setpoints.1.lock().unwrap(), vec![(11.0, 268.0, 0.05)]);
    let expected: [[f32; 4]; 3] = [
        [1.0, -1.0, -1.0, 0.2],
        [1.0, -0.4, -1.0, 0.0],
        [0.4, 0.0, 0.0, 0.0],
    ];
    for (got, want) in actions.iter().zip(expected) {
        let close = got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-6);
        assert!(close, "actions {got:?}, expected {want:?}");
    }
    assert!(actions[3..].iter().flatten().all(|a| a.abs() < 1e-6));
    for (y, t) in last_yaw.iter().zip(&targets) {
        assert!((y - t).abs() < 1e-9, "{last_yaw:?}");
    }
}

#[test]
fn lut_controller_converges_to_the_lut_yaws_under_steady_inflow() {
    let mut env = uniform_env();
    let grid = LutGrid {
        ws_ms: Axis {
            start: 9.0,
            step: 1.0,
            count: 3,
        },
        wd_deg: Axis {
            start: 268.0,
            step: 2.0,
            count: 5,
        },
        ti: 0.05,
    };
    let table = YawLut::build(
        grid,
        env.layout(),
        env.turbine(),
        &optimize::SteadyExpert::default(),
        &Silent,
    );
    let expected = table.yaw_deg(10.4, 273.0);
    assert!(
        expected[0].abs() > 5.0,
        "a case with wake steering: {expected:?}"
    );
    let mut lut = LutController::new(Arc::new(table), 0.05, 0.05);
    let cond = steady(10.4, 273.0, [-4.0, 6.0, 0.0, 0.0], 3.0);
    let mut yaw = Vec::new();
    run_episode(&mut env, &mut lut, 0, &cond, |_, _, step| {
        yaw = step.info.yaw_deg.clone();
    })
    .unwrap();
    let (ws_hat, wd_hat) = lut.estimate().unwrap();
    assert!((ws_hat - 10.4).abs() < 1e-6 && (wd_hat - 273.0).abs() < 1e-6);
    for (y, e) in yaw.iter().zip(&expected) {
        assert!((y - e).abs() < 1e-6, "yaws {yaw:?}, table {expected:?}");
    }
}

fn tensor(name: &str, shape: &[usize], fill: f32) -> NamedTensor {
    NamedTensor {
        name: name.into(),
        shape: shape.to_vec(),
        data: (0..shape.iter().product::<usize>())
            .map(|k| fill * ((k % 7) as f32 - 3.0))
            .collect(),
    }
}

fn policy_file(dir: &std::path::Path, obs: usize, act: usize) -> std::path::PathBuf {
    let h = 16;
    let path = dir.join(format!("policy_{obs}_{act}.bin"));
    let tensors = [
        tensor("hidden.0.weight", &[h, obs], 0.05),
        tensor("hidden.0.bias", &[h], 0.01),
        tensor("hidden.1.weight", &[h, h], 0.05),
        tensor("hidden.1.bias", &[h], 0.01),
        tensor("mean.weight", &[act, h], 0.2),
        tensor("mean.bias", &[act], 0.1),
        tensor("log_std.weight", &[act, h], 0.01),
        tensor("log_std.bias", &[act], -0.5),
        NamedTensor {
            name: "log_std_bounds".into(),
            shape: vec![2],
            data: vec![-5.0, 2.0],
        },
    ];
    write_weights(&path, &tensors).unwrap();
    path
}

#[test]
fn a_policy_file_with_wrong_dimensions_is_refused() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path();
    let config = EnvConfig::default();
    for (obs, act) in [(20, 4), (24, 3)] {
        let path = policy_file(dir, obs, act);
        let err = PolicyController::load(&path, false, &config)
            .unwrap_err()
            .to_string();
        assert!(err.contains(&path.display().to_string()), "{err}");
        assert!(
            err.contains(&format!("observation dim {obs} and action dim {act}")),
            "{err}"
        );
        assert!(err.contains("needs 24 and 4"), "{err}");
    }
    // The right dimensions drive an episode, deterministically or not.
    let path = policy_file(dir, 24, 4);
    let mut env = uniform_env();
    let cond = steady(9.0, 280.0, [0.0; 4], 1.0);
    for stochastic in [false, true] {
        let mut policy = PolicyController::load(&path, stochastic, &config).unwrap();
        let run = |policy: &mut dyn Controller, env: &mut WindFarmEnv| {
            let mut actions = Vec::new();
            run_episode(env, policy, 5, &cond, |_, action, _| {
                actions.push(action.to_vec())
            })
            .unwrap();
            actions
        };
        let (a, b) = (run(&mut policy, &mut env), run(&mut policy, &mut env));
        assert_eq!(a, b, "same seed, same actions");
        assert!(a.iter().flatten().all(|v| (-1.0..=1.0).contains(v)));
        assert!(a.iter().flatten().any(|v| v.abs() > 1e-3));
    }
}

/// One episode of `controller`: every step's observation and action as the controller produced
/// it, and (for a labelling controller) the label the cell held after the step's action.
fn trajectory(
    controller: &mut dyn Controller,
    labels: Option<&actor::env::controllers::labelling::LabelCell>,
) -> Vec<(Vec<f32>, Vec<f32>, Vec<f32>)> {
    let mut env = uniform_env();
    let cond = steady(9.0, 275.0, [6.0, -4.0, 0.0, 9.0], 3.0);
    let mut steps = Vec::new();
    run_episode(&mut env, controller, 11, &cond, |obs, action, _| {
        let label = labels.map_or_else(Vec::new, |cell| cell.lock().unwrap().clone());
        steps.push((obs.to_vec(), action.to_vec(), label));
    })
    .unwrap();
    steps
}

/// The expert's action on measurements, checked against a labelling controller's label of the
/// same step: an independent expert beside it, seeing what it sees.
struct LabelCheck {
    labelling: LabellingController,
    expert: ExpertController,
    compared: usize,
}

impl Controller for LabelCheck {
    fn kind(&self) -> actor::env::controllers::ControllerKind {
        self.labelling.kind()
    }
    fn begin_episode(
        &mut self,
        start: &actor::env::controllers::EpisodeStart<'_>,
    ) -> Result<(), actor::env::controllers::ControllerError> {
        self.expert.begin_episode(start)?;
        self.labelling.begin_episode(start)
    }
    fn act(&mut self, m: &actor::env::Measurements<'_>, action: &mut [f32]) {
        self.labelling.act(m, action);
        let mut own = vec![0.0; action.len()];
        self.expert.act(m, &mut own);
        let label = self.labelling.labels().lock().unwrap().clone();
        assert_eq!(
            label, own,
            "the label is the expert's action on these measurements"
        );
        self.compared += 1;
    }
}

#[test]
fn a_labelling_rollout_labels_every_state_with_the_experts_action_and_mixes_by_its_share() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let config = EnvConfig::default();
    let path = policy_file(dir_tmp.path(), 24, 4);
    let policy = || PolicyController::load(&path, true, &config).unwrap();
    let setpoints = Arc::new(Fixed(vec![14.0, 0.0, -9.0, 2.0], Default::default()));
    let expert = || ExpertController::new(setpoints.clone());
    // β = 0: the farm follows the policy exactly as a plain policy episode does.
    let alone = trajectory(&mut policy(), None);
    let mut never = LabellingController::new(policy(), expert(), 0.0);
    let cell = never.labels();
    let labelled = trajectory(&mut never, Some(&cell));
    assert_eq!(alone.len(), labelled.len());
    for ((obs, action, _), (l_obs, l_action, label)) in alone.iter().zip(&labelled) {
        assert_eq!(
            (obs, action),
            (l_obs, l_action),
            "β = 0 runs the policy untouched"
        );
        assert_eq!(label.len(), 4);
    }
    assert!(
        labelled.iter().any(|(_, a, l)| a != l),
        "the policy does not act as the expert would"
    );
    // β = 1: the expert acts, and the episode is the expert's own.
    let experts_own = trajectory(&mut expert(), None);
    let mut always = LabellingController::new(policy(), expert(), 1.0);
    let cell = always.labels();
    let steered = trajectory(&mut always, Some(&cell));
    for ((obs, action, _), (s_obs, s_action, label)) in experts_own.iter().zip(&steered) {
        assert_eq!(
            (obs, action),
            (s_obs, s_action),
            "β = 1 is the expert's episode"
        );
        assert_eq!(label, action);
    }
    // β = 0.5: about half the steps are the expert's, and every label is its action there.
    let mut check = LabelCheck {
        labelling: LabellingController::new(policy(), expert(), 0.5),
        expert: expert(),
        compared: 0,
    };
    let mixed = trajectory(&mut check, None);
    assert_eq!(check.compared, mixed.len());
    let mut half = LabellingController::new(policy(), expert(), 0.5);
    let cell = half.labels();
    let mixed = trajectory(&mut half, Some(&cell));
    let by_expert = mixed.iter().filter(|(_, a, l)| a == l).count();
    let share = by_expert as f64 / mixed.len() as f64;
    assert!(
        (0.3..0.7).contains(&share),
        "{by_expert} of {} steps",
        mixed.len()
    );
}
