//! Steady DWM regression against docs/physics/dwm.md, "Reference figures": two DTU 10 MW turbines
//! 5D apart in uniform 10 m/s inflow, TI 0.05, dt 5 s, 600 s, no wake-added turbulence.

use std::sync::Arc;

use actor::physics::dwm::{DwmConfig, DwmFarm, UniformInflow};
use actor::physics::layout::Layout;
use actor::physics::turbine::Turbine;

fn steady_pair(upstream_yaw_deg: f64) -> DwmFarm {
    let turbine = Turbine::dtu10mw();
    let d = turbine.diameter_m;
    let layout = Layout::new(vec![0.0, 5.0 * d], vec![0.0, 0.0]).unwrap();
    let config = DwmConfig {
        added_turbulence: false,
        ..DwmConfig::default()
    };
    let inflow = Arc::new(UniformInflow { ws_ms: 10.0 });
    let mut farm = DwmFarm::new(&layout, turbine, 270.0, 10.0, 0.05, inflow, config).unwrap();
    farm.set_yaw_deg(0, upstream_yaw_deg);
    for _ in 0..120 {
        farm.step();
    }
    farm
}

fn within(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        ((got - want) / want).abs() <= rel,
        "{what}: got {got}, want {want} (±{:.1} %)",
        rel * 100.0
    );
}

#[test]
fn aligned_pair_matches_the_reference() {
    let farm = steady_pair(0.0);
    within(farm.rotor_wind_ms(1)[0], 5.3406, 0.01, "downstream u");
    within(farm.power_w(1), 986.0e3, 0.01, "downstream power");
    within(farm.farm_power_w(), 7835.3e3, 0.01, "farm power");
}

#[test]
fn yawed_pair_matches_the_reference() {
    let farm = steady_pair(20.0);
    let d = farm.turbine().diameter_m;
    let x0 = farm.hubs_m()[0][0];
    for (dist_d, want_m) in [(2.5, -41.9), (5.0, -81.3)] {
        let y = farm
            .wake_centre_m(0, x0 + dist_d * d)
            .expect("wake reaches the point")[0];
        assert!(
            (y - want_m).abs() <= 2.0,
            "wake centre at {dist_d}D: {y} m, want {want_m} m"
        );
    }
    let wind = farm.rotor_wind_ms(1);
    within(wind[0], 7.861, 0.01, "downstream u");
    within(wind[1], -0.737, 0.01, "downstream v");
    within(farm.power_w(1), 3347.4e3, 0.01, "downstream power");
    within(farm.farm_power_w(), 9077.2e3, 0.01, "farm power");
    let gain = farm.farm_power_w() / steady_pair(0.0).farm_power_w() - 1.0;
    assert!((gain - 0.158).abs() < 0.01, "steering gain {gain}");
}
