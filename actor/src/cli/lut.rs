//! `actor lut`: build and query the yaw look-up table of the LUT baseline (docs/physics/lut.md).
//!
//! * `actor lut build --out lut.csv`: the default grid (4–25 m/s by 1, 0–359° by 1, TI 0.05) for the
//!   paper's farm, on all cores with a progress bar;
//! * `actor lut query --lut lut.csv --ws 11.3 --wd 272.5`: the interpolated yaws.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::bail;

use super::steady::{check_direction_deg, OptimizerArgs, SteadyFarmArgs};
use crate::env::progress_bar;
use crate::physics::lut::{Axis, LutGrid, YawLut};

/// Arguments of `actor lut`.
#[derive(Debug, clap::Args)]
pub struct LutArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: LutCommand,
}

/// The sub-commands of `actor lut`.
#[derive(Debug, clap::Subcommand)]
pub enum LutCommand {
    /// Optimise every grid point and write the table.
    Build(BuildArgs),
    /// Interpolate the yaws at one wind speed and direction.
    Query(QueryArgs),
}

/// Arguments of `actor lut build`.
#[derive(Debug, clap::Args)]
pub struct BuildArgs {
    /// Output CSV file.
    #[arg(long)]
    pub out: PathBuf,
    /// Lowest wind speed, m/s.
    #[arg(long, default_value_t = 4.0)]
    pub ws_min: f64,
    /// Highest wind speed, m/s.
    #[arg(long, default_value_t = 25.0)]
    pub ws_max: f64,
    /// Wind speed step, m/s.
    #[arg(long, default_value_t = 1.0)]
    pub ws_step: f64,
    /// Wind direction step, degrees (the directions cover 0–360°; 360 must be a multiple).
    #[arg(long, default_value_t = 1.0)]
    pub wd_step: f64,
    /// Turbulence intensity of the table.
    #[arg(long, default_value_t = 0.05)]
    pub ti: f64,
    /// The farm.
    #[command(flatten)]
    pub farm: SteadyFarmArgs,
    /// The optimiser.
    #[command(flatten)]
    pub optimizer: OptimizerArgs,
}

impl BuildArgs {
    fn grid(&self) -> anyhow::Result<LutGrid> {
        let axis_count = |span: f64, step: f64, name: &str| -> anyhow::Result<usize> {
            let steps = span / step;
            if !(steps >= 0.0 && (steps - steps.round()).abs() < 1e-9) {
                bail!("--{name}-step {step} must divide the range {span} into whole steps");
            }
            Ok(steps.round() as usize)
        };
        let ws_count = axis_count(self.ws_max - self.ws_min, self.ws_step, "ws")? + 1;
        let wd_count = axis_count(360.0, self.wd_step, "wd")?;
        let grid = LutGrid {
            ws_ms: Axis {
                start: self.ws_min,
                step: self.ws_step,
                count: ws_count,
            },
            wd_deg: Axis {
                start: 0.0,
                step: self.wd_step,
                count: wd_count,
            },
            ti: self.ti,
        };
        grid.validate()?;
        Ok(grid)
    }
}

/// Arguments of `actor lut query`.
#[derive(Debug, clap::Args)]
pub struct QueryArgs {
    /// The table (CSV written by `actor lut build`).
    #[arg(long)]
    pub lut: PathBuf,
    /// Wind speed, m/s (within the table's range).
    #[arg(long, allow_negative_numbers = true)]
    pub ws: f64,
    /// Wind direction, degrees (0–360).
    #[arg(long, allow_negative_numbers = true)]
    pub wd: f64,
    /// Print JSON (key yaw_deg).
    #[arg(long)]
    pub json: bool,
}

/// Runs `actor lut`.
pub fn run(args: LutArgs) -> anyhow::Result<()> {
    match args.command {
        LutCommand::Build(args) => build(args),
        LutCommand::Query(args) => query(args),
    }
}

fn build(args: BuildArgs) -> anyhow::Result<()> {
    let grid = args.grid()?;
    let (turbine, layout) = args.farm.load()?;
    let expert = args.optimizer.expert(args.farm.deficit)?;
    let started = Instant::now();
    let lut = progress_bar::build_lut(grid, &layout, &turbine, &expert);
    let build_s = started.elapsed().as_secs_f64();
    lut.write_csv(&args.out)?;
    println!(
        "wrote {}: {} speeds × {} directions × {} turbines, built in {build_s:.2} s on {} threads",
        args.out.display(),
        grid.ws_ms.count,
        grid.wd_deg.count,
        layout.len(),
        rayon::current_num_threads()
    );
    Ok(())
}

fn query(args: QueryArgs) -> anyhow::Result<()> {
    let lut = YawLut::read_csv(&args.lut)?;
    let speeds = lut.grid.ws_ms;
    if !(args.ws >= speeds.start && args.ws <= speeds.end()) {
        bail!(
            "--ws {} m/s is outside the table's {}–{} m/s",
            args.ws,
            speeds.start,
            speeds.end()
        );
    }
    check_direction_deg(args.wd)?;
    let yaw_deg = lut.yaw_deg(args.ws, args.wd);
    if args.json {
        println!("{}", serde_json::json!({ "yaw_deg": yaw_deg }));
    } else {
        let yaws: Vec<String> = yaw_deg.iter().map(|y| format!("{y:.3}")).collect();
        println!("yaw (deg): {}", yaws.join(", "));
    }
    Ok(())
}
