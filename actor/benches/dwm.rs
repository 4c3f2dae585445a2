//! DWM farm step cost (docs/physics/dwm.md, "Cost"): simulated seconds per CPU-second for the
//! paper's 2 × 2 farm at dt = 5 s with the default Mann box (4096 × 128 × 32, generated once) and
//! wake-added turbulence, and the growth of the step cost with 4 × 4 and 8 × 8 grids (5D spacing,
//! same box), with the fitted exponent of cost ∝ N^p printed. Timings are single-threaded wall
//! clock.

use std::sync::Arc;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};

use actor::physics::dwm::inflow::InflowField;
use actor::physics::dwm::setup::{build_inflow, InflowKind};
use actor::physics::dwm::{DwmConfig, DwmFarm};
use actor::physics::layout::Layout;
use actor::physics::turbine::Turbine;

fn spun_up_farm(n_side: usize, inflow: Arc<dyn InflowField>) -> DwmFarm {
    let turbine = Turbine::dtu10mw();
    let layout = Layout::grid(n_side, n_side, 5.0, 5.0, turbine.diameter_m).unwrap();
    let mut farm = DwmFarm::new(
        &layout,
        turbine,
        270.0,
        10.0,
        0.05,
        inflow,
        DwmConfig::default(),
    )
    .unwrap();
    for (i, yaw) in (0..farm.len()).zip([20.0, 0.0].iter().cycle()) {
        farm.set_yaw_target_deg(i, *yaw);
    }
    // Spin up until the particle rings are full (the longest ring spans about 1.2 X_farm / U).
    let spin_steps = 60 + (1.2 * 5.0 * (n_side - 1) as f64 * 178.3 / 10.0 / 5.0) as usize;
    (0..spin_steps).for_each(|_| farm.step());
    farm
}

/// Mean seconds per step over `steps` steps.
fn time_steps(farm: &mut DwmFarm, steps: usize) -> f64 {
    let start = Instant::now();
    (0..steps).for_each(|_| farm.step());
    start.elapsed().as_secs_f64() / steps as f64
}

fn dwm_benches(c: &mut Criterion) {
    let start = Instant::now();
    let inflow = build_inflow(InflowKind::Box, 10.0, 0.05, 1, None).expect("default Mann box");
    println!(
        "default Mann box generated in {:.1} s",
        start.elapsed().as_secs_f64()
    );

    let mut group = c.benchmark_group("dwm_step");
    group.sample_size(20);
    let mut costs = Vec::new();
    for n_side in [2, 4, 8] {
        let mut farm = spun_up_farm(n_side, inflow.clone());
        group.bench_function(format!("{n_side}x{n_side}"), |b| b.iter(|| farm.step()));
        let steps = if n_side == 8 { 100 } else { 2000 };
        let per_step_s = time_steps(&mut farm, steps);
        costs.push(((n_side * n_side) as f64, per_step_s));
        println!(
            "{n_side}x{n_side}: {:.1} µs per 5 s step, {:.0} simulated s per CPU-s",
            per_step_s * 1e6,
            5.0 / per_step_s
        );
    }
    group.finish();
    let (first, last) = (costs[0], costs[costs.len() - 1]);
    let exponent = (last.1 / first.1).ln() / (last.0 / first.0).ln();
    let mid = costs[1];
    let exponent_4_16 = (mid.1 / first.1).ln() / (mid.0 / first.0).ln();
    println!("step cost ∝ N^{exponent:.2} over 4…64 turbines (N^{exponent_4_16:.2} from 4 to 16)");
}

criterion_group!(benches, dwm_benches);
criterion_main!(benches);
