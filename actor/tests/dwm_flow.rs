//! The flow-field snapshot and the wake-added turbulence of the DWM farm (docs/physics/dwm.md,
//! "Wind at a point" and "Added turbulence").

use std::sync::Arc;

use actor::physics::dwm::added_turbulence::AddedTurbulence;
use actor::physics::dwm::flow_map::FlowMap;
use actor::physics::dwm::inflow::FluctuationField;
use actor::physics::dwm::{DwmConfig, DwmFarm, UniformInflow};
use actor::physics::layout::Layout;
use actor::physics::turbine::Turbine;
use actor::physics::turbulence::field::TurbulenceBox;
use actor::physics::turbulence::params::{BoxSpec, MannParams, ScalingMethod};

const D: f64 = 178.3;

fn pair(config: DwmConfig) -> DwmFarm {
    let layout = Layout::new(vec![0.0, 5.0 * D], vec![0.0, 0.0]).unwrap();
    let inflow = Arc::new(UniformInflow { ws_ms: 10.0 });
    DwmFarm::new(
        &layout,
        Turbine::dtu10mw(),
        270.0,
        10.0,
        0.05,
        inflow,
        config,
    )
    .unwrap()
}

#[test]
fn snapshot_shows_the_wakes_and_writes_a_png() {
    let mut farm = pair(DwmConfig {
        added_turbulence: false,
        ..DwmConfig::default()
    });
    farm.set_yaw_deg(0, 20.0);
    (0..60).for_each(|_| farm.step());
    let map = FlowMap::sample(&farm, 20.0);
    let at = |x: f64, y: f64| {
        let i = map.x_m.iter().position(|&c| c >= x).unwrap();
        let j = map.y_m.iter().position(|&c| c <= y).unwrap();
        map.speed_ms[j * map.x_m.len() + i]
    };
    let hub = farm.hubs_m()[0];
    assert!(at(hub[0] - 1.5 * D, hub[1]) > 9.99, "free stream upstream");
    assert!(
        at(hub[0] + 2.0 * D, hub[1] + 2.2 * D) > 9.99,
        "free stream beside the wake"
    );
    let centre = farm.wake_centre_m(0, hub[0] + 3.0 * D).unwrap();
    assert!(centre[0] < -20.0, "the yawed wake is deflected to −y");
    assert!(
        at(
            hub[0] + 3.0 * D,
            centre[0] + 0.5 * farm.turbine().radius_m()
        ) < 7.0,
        "slow wake"
    );

    let path_dir = tempfile::tempdir().unwrap();
    let path = path_dir.path().join("dwm_flow.png");
    map.draw_png(&farm, 2, "yawed wake", &path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

/// A small isotropic unit field (32³ at the default box spacing) for the added turbulence.
fn small_unit_field() -> (Arc<TurbulenceBox>, [f64; 3]) {
    let dx_m = BoxSpec::default().dx_m;
    let spec = BoxSpec {
        seed: 0,
        n: [32, 32, 32],
        dx_m,
        mann: MannParams {
            ae_initial: 1.0,
            l_m: D / 16.0,
            gamma: 0.0,
        },
        target_ti: 1.0,
        ws_ms: 1.0,
        scaling: ScalingMethod::SampleStd,
        low_wavenumber_correction: false,
    };
    (Arc::new(TurbulenceBox::generate(&spec).unwrap()), dx_m)
}

#[test]
fn added_turbulence_perturbs_only_waked_rotors_around_the_same_mean() {
    let (field, dx_m) = small_unit_field();
    let field: Arc<dyn FluctuationField> = field;
    let plain_config = DwmConfig {
        added_turbulence: false,
        ..DwmConfig::default()
    };
    let mut plain = pair(plain_config);
    let mut noisy =
        pair(plain_config).with_added_turbulence(AddedTurbulence::new(field, dx_m, 2, 10.0));
    assert!(noisy.config().added_turbulence);
    let (mut sum_plain, mut sum_noisy, mut max_diff) = (0.0, 0.0, 0.0f64);
    for step in 0..400 {
        plain.step();
        noisy.step();
        assert_eq!(
            plain.rotor_wind_ms(0),
            noisy.rotor_wind_ms(0),
            "the upstream rotor sees no wake"
        );
        if step >= 100 {
            let (a, b) = (plain.rotor_wind_ms(1), noisy.rotor_wind_ms(1));
            sum_plain += a[0];
            sum_noisy += b[0];
            max_diff = max_diff.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
        }
    }
    assert!(
        max_diff > 0.05,
        "added turbulence moves the waked rotor's wind ({max_diff} m/s)"
    );
    let (mean_plain, mean_noisy) = (sum_plain / 300.0, sum_noisy / 300.0);
    assert!(
        (mean_noisy - mean_plain).abs() < 0.05 * mean_plain,
        "{mean_noisy} vs {mean_plain}"
    );
}
