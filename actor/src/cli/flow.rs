//! `actor flow`: a hub-height flow-field snapshot of the DWM farm at time `--t`, drawn to PNG.
//!
//! The yaw targets are set at t = 0 and reached at the actuator's yaw rate.

use std::path::PathBuf;

use anyhow::ensure;
use indicatif::{ProgressBar, ProgressStyle};

use super::simulate::DwmFarmArgs;
use crate::physics::dwm::flow_map::{FlowMap, SCALE_MAX_FRACTION, SCALE_MIN_FRACTION};

/// Arguments of `actor flow`.
#[derive(Debug, clap::Args)]
pub struct FlowArgs {
    /// Farm, inflow and yaw settings.
    #[command(flatten)]
    pub farm: DwmFarmArgs,
    /// Time of the snapshot, s.
    #[arg(long, default_value_t = 3000.0)]
    pub t: f64,
    /// Grid cell of the map, m.
    #[arg(long, default_value_t = 5.0)]
    pub cell: f64,
    /// Output PNG file.
    #[arg(long, default_value = "flow.png")]
    pub out: PathBuf,
}

/// Simulates up to `--t` and writes the snapshot.
pub fn run(args: FlowArgs) -> anyhow::Result<()> {
    ensure!(args.t >= 0.0, "--t must be non-negative, got {}", args.t);
    ensure!(
        args.cell > 0.0,
        "--cell must be positive, got {}",
        args.cell
    );
    let (mut farm, yaw) = args.farm.build()?;
    for (i, &y) in yaw.iter().enumerate() {
        farm.set_yaw_target_deg(i, y);
    }
    let steps = (args.t / args.farm.dt).round() as usize;
    let bar = ProgressBar::new(steps as u64);
    bar.set_style(ProgressStyle::with_template(
        "{msg} {bar:40} {pos}/{len} steps",
    )?);
    bar.set_message("simulating");
    for _ in 0..steps {
        farm.step();
        bar.inc(1);
    }
    bar.finish_and_clear();
    let map = FlowMap::sample(&farm, args.cell);
    let title = format!("Hub-height wind speed, DWM farm at t = {} s", args.t);
    map.draw_png(&farm, 1, &title, &args.out)?;
    println!(
        "wrote {} ({} × {} cells of {} m, t = {} s); colours span {:.2}–{:.2} m/s",
        args.out.display(),
        map.x_m.len(),
        map.y_m.len(),
        args.cell,
        farm.time_s(),
        SCALE_MIN_FRACTION * farm.ws_ms(),
        SCALE_MAX_FRACTION * farm.ws_ms()
    );
    Ok(())
}
