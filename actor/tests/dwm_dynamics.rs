//! Dynamic behaviour of the DWM farm: the advection delay of a yaw step (docs/physics/dwm.md,
//! "Reference behaviours"; docs/environment.md, "Reference figures"), reproducibility, identical
//! inflow for an agent/baseline pair, and invariance under rotation.

use std::sync::Arc;

use actor::physics::dwm::inflow::InflowField;
use actor::physics::dwm::setup::{box_spec, build_inflow, InflowKind};
use actor::physics::dwm::{DwmConfig, DwmFarm, SweptInflow, UniformInflow};
use actor::physics::layout::Layout;
use actor::physics::turbine::Turbine;
use actor::physics::turbulence::field::TurbulenceBox;
use actor::physics::turbulence::params::{BoxSpec, ScalingMethod};

const D: f64 = 178.3;

fn no_added() -> DwmConfig {
    DwmConfig {
        added_turbulence: false,
        ..DwmConfig::default()
    }
}

fn farm(layout: &Layout, wd_deg: f64, inflow: Arc<dyn InflowField>, config: DwmConfig) -> DwmFarm {
    let ws = inflow.mean_speed_ms();
    DwmFarm::new(layout, Turbine::dtu10mw(), wd_deg, ws, 0.05, inflow, config).unwrap()
}

/// A small Mann box (256 × 32 × 16 at the default spacing, sample-std scaling, no low-wavenumber
/// correction, so that it generates fast) swept at 10 m/s.
fn small_box(seed: u64) -> Arc<dyn InflowField> {
    let spec = BoxSpec {
        scaling: ScalingMethod::SampleStd,
        low_wavenumber_correction: false,
        ..box_spec(seed, 10.0, 0.05, Some([256, 32, 16]))
    };
    let field = TurbulenceBox::generate(&spec).unwrap();
    Arc::new(SweptInflow::new(10.0, Arc::new(field)))
}

#[test]
fn upstream_yaw_step_reaches_the_downstream_rotor_after_about_5d_over_u() {
    let layout = Layout::new(vec![0.0, 5.0 * D], vec![0.0, 0.0]).unwrap();
    let mut farm = farm(
        &layout,
        270.0,
        Arc::new(UniformInflow { ws_ms: 10.0 }),
        no_added(),
    );
    for _ in 0..120 {
        farm.step();
    }
    let (up0, down0) = (farm.power_w(0), farm.power_w(1));
    let t0 = farm.time_s();
    farm.set_yaw_deg(0, 20.0);
    farm.step();
    assert!(
        farm.power_w(0) < 0.9 * up0,
        "the yawed rotor responds at once"
    );
    let mut delay_s = None;
    while farm.time_s() - t0 < 400.0 {
        if (farm.power_w(1) - down0).abs() > 1e-6 * down0 {
            delay_s = Some(farm.time_s() - t0);
            break;
        }
        farm.step();
    }
    let advection_s = 5.0 * D / 10.0;
    let delay_s = delay_s.expect("the downstream rotor responds");
    assert!(
        delay_s > 0.8 * advection_s && delay_s < 1.6 * advection_s,
        "downstream response after {delay_s} s, 5D/U = {advection_s} s"
    );
}

fn run_powers(mut farm: DwmFarm, steps: usize) -> Vec<u64> {
    let mut bits = Vec::new();
    for _ in 0..steps {
        farm.step();
        bits.extend((0..farm.len()).map(|i| farm.power_w(i).to_bits()));
        bits.push(farm.measured_wd_deg(farm.len() - 1).to_bits());
    }
    bits
}

#[test]
fn same_seed_gives_bit_identical_runs() {
    let layout = Layout::paper_2x2(D);
    let a = run_powers(farm(&layout, 270.0, small_box(7), no_added()), 80);
    let b = run_powers(farm(&layout, 270.0, small_box(7), no_added()), 80);
    assert_eq!(a, b);
    let c = run_powers(farm(&layout, 270.0, small_box(8), no_added()), 80);
    assert_ne!(a, c, "another seed gives another run");
    let noise = || build_inflow(InflowKind::Noise, 10.0, 0.05, 3, None).unwrap();
    assert_eq!(
        run_powers(farm(&layout, 270.0, noise(), no_added()), 40),
        run_powers(farm(&layout, 270.0, noise(), no_added()), 40)
    );
}

#[test]
fn agent_and_baseline_farms_see_identical_ambient_inflow() {
    let layout = Layout::paper_2x2(D);
    let inflow = small_box(2);
    let mut agent = farm(&layout, 270.0, inflow.clone(), no_added());
    let mut baseline = farm(&layout, 270.0, inflow, no_added());
    agent.set_yaw_target_deg(1, 15.0);
    agent.set_yaw_target_deg(3, -10.0);
    for _ in 0..100 {
        agent.step();
        baseline.step();
        // Turbines 0 and 2 face the undisturbed inflow (turbines 1 and 3 stand downstream of them).
        for i in [0, 2] {
            assert_eq!(agent.rotor_wind_ms(i), baseline.rotor_wind_ms(i));
        }
        let upstream = [-3.0 * D, 2.5 * D, 119.0];
        assert_eq!(agent.wind_at_ms(upstream), baseline.wind_at_ms(upstream));
    }
    assert_ne!(
        agent.power_w(1),
        baseline.power_w(1),
        "the farms do differ downstream"
    );
}

#[test]
fn rotated_farm_gives_the_same_powers_in_uniform_inflow() {
    // An irregular three-turbine farm with waked, partially waked and free rotors.
    let (east, north) = (vec![0.0, 4.0 * D, 8.5 * D], vec![0.0, 0.4 * D, -0.3 * D]);
    let reference = {
        let mut f = farm(
            &Layout::new(east.clone(), north.clone()).unwrap(),
            270.0,
            Arc::new(UniformInflow { ws_ms: 9.0 }),
            no_added(),
        );
        f.set_yaw_deg(0, 15.0);
        (0..100).for_each(|_| f.step());
        (0..3).map(|i| f.power_w(i)).collect::<Vec<_>>()
    };
    for theta_deg in [37.0f64, 90.0, 180.0, 233.0, -61.0] {
        // Rotating the layout by −θ and the wind direction by +θ leaves the flow frame unchanged.
        let (s, c) = theta_deg.to_radians().sin_cos();
        let e: Vec<f64> = east
            .iter()
            .zip(&north)
            .map(|(&e, &n)| c * e + s * n)
            .collect();
        let n: Vec<f64> = east
            .iter()
            .zip(&north)
            .map(|(&e, &n)| -s * e + c * n)
            .collect();
        let mut f = farm(
            &Layout::new(e, n).unwrap(),
            270.0 + theta_deg,
            Arc::new(UniformInflow { ws_ms: 9.0 }),
            no_added(),
        );
        f.set_yaw_deg(0, 15.0);
        (0..100).for_each(|_| f.step());
        for (i, want) in reference.iter().enumerate() {
            let got = f.power_w(i);
            assert!(
                (got - want).abs() <= 1e-6 * want,
                "θ = {theta_deg}°, turbine {i}: {got} W vs {want} W"
            );
        }
    }
    let free_w = Turbine::dtu10mw().power_w(9.0);
    assert!(
        reference[2] < 0.8 * free_w,
        "the last turbine is waked: {reference:?}"
    );
}
