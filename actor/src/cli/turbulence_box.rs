//! `actor box`: generate a Mann turbulence box into a HAWC2 box directory, or print the
//! statistics of one (docs/physics/mann-boxes.md).
//!
//! ```text
//! actor box generate --seed 1 --ti 0.05 --ws 10 --out DIR [--n 4096,128,32] [--dx 8.915,17.83,17.83]
//!                    [--length-scale 33.6] [--gamma 3.9] [--scaling spectral|std] [--no-correction]
//! actor box stats DIR [--json]
//! ```

use anyhow::Context;
use std::path::PathBuf;

use crate::env::progress_bar;
use crate::physics::turbulence::params::ROTOR_DIAMETER_M;
use crate::physics::turbulence::stats::BoxStats;
use crate::physics::turbulence::{generator, hawc2, BoxSpec, MannParams, ScalingMethod};

/// Arguments of `actor box`.
#[derive(Debug, clap::Args)]
pub struct BoxArgs {
    /// What to do with boxes.
    #[command(subcommand)]
    pub action: BoxAction,
}

/// The `actor box` actions.
#[derive(Debug, clap::Subcommand)]
pub enum BoxAction {
    /// Generate a box and write it as HAWC2 files (u.turb, v.turb, w.turb, box.json).
    Generate(GenerateArgs),
    /// Print mean, standard deviation and TI of a box directory.
    Stats(StatsArgs),
}

/// TI scaling method on the command line.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ScalingArg {
    /// Theoretical σ_u of the resolvable band (reference behaviour).
    Spectral,
    /// Sample standard deviation of u' equals TI·U exactly.
    Std,
}

/// Arguments of `actor box generate`.
#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// Noise seed.
    #[arg(long)]
    pub seed: u64,
    /// Target turbulence intensity σ_u/U.
    #[arg(long, default_value_t = 0.05)]
    pub ti: f64,
    /// Mean wind speed U in m/s that the TI refers to.
    #[arg(long, default_value_t = 10.0)]
    pub ws: f64,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Grid points N1,N2,N3 (x along the wind, y lateral, z up); N1 even.
    #[arg(long, value_delimiter = ',', default_values_t = [4096usize, 128, 32])]
    pub n: Vec<usize>,
    /// Grid spacing Δx,Δy,Δz in metres (default D/20, D/10, D/10 with D = 178.3 m).
    #[arg(long, value_delimiter = ',',
          default_values_t = [ROTOR_DIAMETER_M / 20.0, ROTOR_DIAMETER_M / 10.0, ROTOR_DIAMETER_M / 10.0])]
    pub dx: Vec<f64>,
    /// Mann length scale L in metres.
    #[arg(long, default_value_t = 33.6)]
    pub length_scale: f64,
    /// Mann shear anisotropy Γ.
    #[arg(long, default_value_t = 3.9)]
    pub gamma: f64,
    /// TI scaling method.
    #[arg(long, value_enum, default_value = "spectral")]
    pub scaling: ScalingArg,
    /// Switch off the low-wavenumber correction (Mann 1998 eq. 47).
    #[arg(long)]
    pub no_correction: bool,
}

/// Arguments of `actor box stats`.
#[derive(Debug, clap::Args)]
pub struct StatsArgs {
    /// Box directory (u.turb, v.turb, w.turb, box.json).
    pub dir: PathBuf,
    /// Print JSON (keys mean_ms, std_ms, ti, target_ti, n, dx_m).
    #[arg(long)]
    pub json: bool,
}

/// Runs `actor box`.
pub fn run(args: BoxArgs) -> anyhow::Result<()> {
    match args.action {
        BoxAction::Generate(a) => generate(a),
        BoxAction::Stats(a) => stats(a),
    }
}

fn generate(a: GenerateArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.n.len() == 3,
        "--n needs three values N1,N2,N3, got {:?}",
        a.n
    );
    anyhow::ensure!(
        a.dx.len() == 3,
        "--dx needs three values in metres, got {:?}",
        a.dx
    );
    let spec = BoxSpec {
        seed: a.seed,
        n: [a.n[0], a.n[1], a.n[2]],
        dx_m: [a.dx[0], a.dx[1], a.dx[2]],
        mann: MannParams {
            l_m: a.length_scale,
            gamma: a.gamma,
            ..MannParams::default()
        },
        target_ti: a.ti,
        ws_ms: a.ws,
        scaling: match a.scaling {
            ScalingArg::Spectral => ScalingMethod::Spectral,
            ScalingArg::Std => ScalingMethod::SampleStd,
        },
        low_wavenumber_correction: !a.no_correction,
    };
    spec.validate()?;
    let bar = progress_bar::bar("[{bar:30}] {pos}/{len} {msg} ({elapsed})");
    let started = std::time::Instant::now();
    let tbox = generator::generate(&spec, &bar)?;
    bar.finish_and_clear();
    hawc2::write(&tbox, &a.out)?;
    let meta = tbox.meta();
    println!(
        "box seed {} n {:?} written to {} in {:.1} s: ae {:.5}, scale {:.4}",
        spec.seed,
        spec.n,
        a.out.display(),
        started.elapsed().as_secs_f64(),
        meta.ae.unwrap_or(f64::NAN),
        meta.scale
    );
    Ok(())
}

fn stats(a: StatsArgs) -> anyhow::Result<()> {
    let tbox = hawc2::read(&a.dir, false)
        .with_context(|| format!("cannot read box {}", a.dir.display()))?;
    let s = BoxStats::of(&tbox);
    if a.json {
        println!("{}", serde_json::to_string(&s)?);
    } else {
        let ti =
            s.ti.map_or("unknown (no ws_ms in box.json)".to_string(), |t| {
                format!("{t:.4}")
            });
        println!(
            "n {:?}, dx {:?} m: mean {:.2e} {:.2e} {:.2e} m/s, std {:.4} {:.4} {:.4} m/s, TI {ti}",
            s.n,
            s.dx_m,
            s.mean_ms[0],
            s.mean_ms[1],
            s.mean_ms[2],
            s.std_ms[0],
            s.std_ms[1],
            s.std_ms[2]
        );
    }
    Ok(())
}
