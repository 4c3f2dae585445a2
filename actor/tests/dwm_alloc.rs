//! The DWM step allocates nothing (docs/physics/dwm.md, "Cost": everything is preallocated at
//! construction).

use std::alloc::{GlobalAlloc, Layout as AllocLayout, System};
use std::cell::Cell;
use std::sync::Arc;

use actor::physics::dwm::added_turbulence::AddedTurbulence;
use actor::physics::dwm::inflow::WhiteNoiseField;
use actor::physics::dwm::setup::{build_inflow, InflowKind};
use actor::physics::dwm::{DwmConfig, DwmFarm};
use actor::physics::layout::Layout;
use actor::physics::turbine::Turbine;

/// The system allocator, counting the allocations of each thread (the test harness allocates on
/// threads of its own).
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: AllocLayout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: AllocLayout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_a_turbulent_farm_allocates_nothing() {
    let d = 178.3;
    let inflow = build_inflow(InflowKind::Noise, 10.0, 0.05, 5, None).unwrap();
    let config = DwmConfig {
        added_turbulence: false,
        ..DwmConfig::default()
    };
    let unit = WhiteNoiseField {
        seed: 9,
        sigma_ms: 1.0,
        cell_m: [d / 20.0, d / 10.0, d / 10.0],
    };
    let added = AddedTurbulence::new(Arc::new(unit), unit.cell_m, 4, 10.0);
    let mut farm = DwmFarm::new(
        &Layout::paper_2x2(d),
        Turbine::dtu10mw(),
        275.0,
        10.0,
        0.05,
        inflow,
        config,
    )
    .unwrap()
    .with_added_turbulence(added);
    farm.set_yaw_target_deg(0, 20.0);
    farm.step();
    let before = ALLOCATIONS.with(Cell::get);
    for _ in 0..200 {
        farm.step();
    }
    let during = ALLOCATIONS.with(Cell::get) - before;
    assert_eq!(during, 0, "{during} allocations in 200 steps");
    assert!(farm.power_w(1) > 0.0);
}
