//! Sample statistics of a box: per-component mean and standard deviation, and the measured TI
//! `σ_u / U` (docs/physics/mann-boxes.md, "Reference figures"). Sums run in f64 over fixed chunks
//! combined in order, so the result does not depend on the number of threads.

use rayon::prelude::*;
use serde::Serialize;

use super::field::TurbulenceBox;

const CHUNK: usize = 1 << 16;

/// Mean and population standard deviation of `values` (two passes, f64).
pub fn mean_std(values: &[f32]) -> (f64, f64) {
    let n = values.len().max(1) as f64;
    let sums: Vec<f64> = values
        .par_chunks(CHUNK)
        .map(|c| c.iter().map(|&v| f64::from(v)).sum())
        .collect();
    let mean = sums.iter().sum::<f64>() / n;
    let sq: Vec<f64> = values
        .par_chunks(CHUNK)
        .map(|c| c.iter().map(|&v| (f64::from(v) - mean).powi(2)).sum())
        .collect();
    (mean, (sq.iter().sum::<f64>() / n).sqrt())
}

/// What `actor box stats --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct BoxStats {
    /// Mean of u', v', w' in m/s.
    pub mean_ms: [f64; 3],
    /// Standard deviation of u', v', w' in m/s.
    pub std_ms: [f64; 3],
    /// Measured `σ_u / U` with `U` from the metadata (`None` if the box records no speed).
    pub ti: Option<f64>,
    /// Target TI recorded with the box, if any.
    pub target_ti: Option<f64>,
    /// Grid points.
    pub n: [usize; 3],
    /// Grid spacing in metres.
    pub dx_m: [f64; 3],
}

impl BoxStats {
    /// Statistics of `tbox`.
    pub fn of(tbox: &TurbulenceBox) -> Self {
        let ms = [0, 1, 2].map(|c| mean_std(tbox.component(c)));
        let meta = tbox.meta();
        Self {
            mean_ms: ms.map(|m| m.0),
            std_ms: ms.map(|m| m.1),
            ti: meta.ws_ms.map(|u| ms[0].1 / u),
            target_ti: meta.target_ti,
            n: meta.n,
            dx_m: meta.dx_m,
        }
    }
}
