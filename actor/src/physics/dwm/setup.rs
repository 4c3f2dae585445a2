//! Building the inputs of a DWM farm: the ambient inflow source and the wake-added turbulence
//! field (docs/physics/dwm.md, "Inflow" and "Added turbulence"), shared by the command line, the
//! environment and the benchmarks.

use std::sync::{Arc, Mutex, OnceLock};

use serde::{Deserialize, Serialize};

use super::added_turbulence::{AddedTurbulence, BOX_POINTS};
use super::inflow::{FluctuationField, InflowField, SweptInflow, UniformInflow, WhiteNoiseField};
use crate::physics::turbulence::field::TurbulenceBox;
use crate::physics::turbulence::params::{BoxSpec, MannParams, ScalingMethod};
use crate::physics::turbulence::TurbulenceError;

/// Which ambient inflow drives a farm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum InflowKind {
    /// Uniform wind, no turbulence.
    Uniform,
    /// A generated Mann box swept with the mean wind.
    Box,
    /// Seeded white noise of standard deviation `TI·U` per component on the box grid.
    Noise,
}

/// The Mann box spec of docs/physics/mann-boxes.md ("Parameters") for seed `seed`, scaled to `ti`
/// at `ws_ms`, with grid `n` (the default `(4096, 128, 32)` when `None`).
pub fn box_spec(seed: u64, ws_ms: f64, ti: f64, n: Option<[usize; 3]>) -> BoxSpec {
    let default = BoxSpec::default();
    BoxSpec {
        seed,
        n: n.unwrap_or(default.n),
        target_ti: ti,
        ws_ms,
        ..default
    }
}

/// The ambient inflow of `kind`: mean `ws_ms`, turbulence intensity `ti`, seed `seed`, box grid
/// `box_n` (default grid when `None`). Generating a full-size box takes seconds.
pub fn build_inflow(
    kind: InflowKind,
    ws_ms: f64,
    ti: f64,
    seed: u64,
    box_n: Option<[usize; 3]>,
) -> Result<Arc<dyn InflowField>, TurbulenceError> {
    let spec = box_spec(seed, ws_ms, ti, box_n);
    Ok(match kind {
        InflowKind::Uniform => Arc::new(UniformInflow { ws_ms }),
        InflowKind::Box => {
            let field = TurbulenceBox::generate(&spec)?;
            Arc::new(SweptInflow::new(ws_ms, Arc::new(field)))
        }
        InflowKind::Noise => {
            let field = WhiteNoiseField {
                seed,
                sigma_ms: ti * ws_ms,
                cell_m: spec.dx_m,
            };
            Arc::new(SweptInflow::new(ws_ms, Arc::new(field)))
        }
    })
}

/// The unit isotropic Mann field of docs/physics/dwm.md, "Added turbulence", on grid spacing `dx_m`
/// for rotor diameter `diameter_m` (`ae = 1`, `L = D/16`, `Γ = 0`, 128³ points, sample std of
/// u′ = 1, fixed seed). Generated once per process and spacing, then shared.
pub fn added_turbulence_field(
    dx_m: [f64; 3],
    diameter_m: f64,
) -> Result<Arc<TurbulenceBox>, TurbulenceError> {
    type Cache = Mutex<Vec<([u64; 4], Arc<TurbulenceBox>)>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = [dx_m[0], dx_m[1], dx_m[2], diameter_m].map(f64::to_bits);
    let mut cache = CACHE
        .get_or_init(Default::default)
        .lock()
        .expect("cache lock");
    if let Some((_, field)) = cache.iter().find(|(k, _)| *k == key) {
        return Ok(field.clone());
    }
    let spec = BoxSpec {
        seed: 0,
        n: [BOX_POINTS; 3],
        dx_m,
        mann: MannParams {
            ae_initial: 1.0,
            l_m: diameter_m / 16.0,
            gamma: 0.0,
        },
        target_ti: 1.0,
        ws_ms: 1.0,
        scaling: ScalingMethod::SampleStd,
        low_wavenumber_correction: false,
    };
    let field = Arc::new(TurbulenceBox::generate(&spec)?);
    cache.push((key, field.clone()));
    Ok(field)
}

/// Wake-added turbulence for `n_turbines` turbines on the default box spacing
/// (docs/physics/mann-boxes.md, "Parameters").
pub fn default_added_turbulence(
    n_turbines: usize,
    ws_ms: f64,
    diameter_m: f64,
) -> Result<AddedTurbulence, TurbulenceError> {
    let dx_m = BoxSpec::default().dx_m;
    let field: Arc<dyn FluctuationField> = added_turbulence_field(dx_m, diameter_m)?;
    Ok(AddedTurbulence::new(field, dx_m, n_turbines, ws_ms))
}
