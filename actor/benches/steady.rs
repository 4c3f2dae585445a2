//! Speed of the steady-state model, the expert and the look-up table.
//!
//! * `farm_power/NxN`: one farm-power evaluation (elements/s = evaluations per second). The yaws
//!   never change, so the farm's checkpoint stays at the first turbine and every call evaluates
//!   the whole farm;
//! * `optimize/NxN`: one Serial-Refine optimisation (8 passes × 9 points) including the farm set-up;
//! * `lut_build/default`: the whole default look-up table (4–25 m/s × 360°) for the paper's farm on
//!   all cores.
//!
//! Grids are N × N at 5D, wind from 270.001° (the optimiser's tie-broken direction), upstream
//! column yawed 20° for the evaluations. Run with `cargo bench -p actor --bench steady`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;

use actor::physics::layout::Layout;
use actor::physics::lut::{LutGrid, YawLut};
use actor::physics::optimize::{optimal_yaws_deg, SteadyExpert};
use actor::physics::progress::Silent;
use actor::physics::steady::{BlondelCathelain2020, SteadyFarm, SteadyInflow};
use actor::physics::turbine::Turbine;

const GRIDS: [usize; 3] = [2, 4, 8];

fn square(n: usize, turbine: &Turbine) -> Layout {
    Layout::grid(n, n, 5.0, 5.0, turbine.diameter_m).expect("valid grid")
}

fn farm_power(c: &mut Criterion) {
    let turbine = Turbine::dtu10mw();
    let mut group = c.benchmark_group("farm_power");
    group.throughput(Throughput::Elements(1));
    for n in GRIDS {
        let layout = square(n, &turbine);
        let inflow = SteadyInflow {
            ws_ms: 10.0,
            wd_deg: 270.001,
            ti: 0.05,
        };
        let mut farm = SteadyFarm::new(&turbine, &layout, BlondelCathelain2020::default(), inflow);
        let yaw_deg: Vec<f64> = (0..layout.len())
            .map(|i| if i % n == 0 { 20.0 } else { 0.0 })
            .collect();
        group.bench_with_input(
            BenchmarkId::from_parameter(format!("{n}x{n}")),
            &yaw_deg,
            |b, yaw| b.iter(|| farm.farm_power_w(black_box(yaw))),
        );
    }
    group.finish();
}

fn optimize(c: &mut Criterion) {
    let turbine = Turbine::dtu10mw();
    let mut group = c.benchmark_group("optimize");
    group.throughput(Throughput::Elements(1));
    for n in GRIDS {
        let layout = square(n, &turbine);
        if n >= 8 {
            group
                .sample_size(10)
                .measurement_time(Duration::from_secs(20));
        }
        group.bench_with_input(
            BenchmarkId::from_parameter(format!("{n}x{n}")),
            &layout,
            |b, layout| b.iter(|| optimal_yaws_deg(layout, &turbine, black_box(10.0), 270.0, 0.05)),
        );
    }
    group.finish();
}

fn lut_build(c: &mut Criterion) {
    let turbine = Turbine::dtu10mw();
    let layout = Layout::paper_2x2(turbine.diameter_m);
    let mut group = c.benchmark_group("lut_build");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(30));
    group.bench_function("default", |b| {
        b.iter(|| {
            YawLut::build(
                LutGrid::default(),
                &layout,
                &turbine,
                &SteadyExpert::default(),
                &Silent,
            )
        })
    });
    group.finish();
}

criterion_group!(benches, farm_power, optimize, lut_build);
criterion_main!(benches);
