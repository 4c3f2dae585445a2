//! Ambient inflow sources for the DWM farm (docs/physics/dwm.md, "Inflow").
//!
//! The ambient wind at flow-frame point `(x, y, z)` and time `t` is `(U + u′, v′, w′)`, where the
//! fluctuation comes from a frozen field swept with the mean wind (Taylor): it is sampled at box
//! coordinates `X = (x − U t, y, z)`. There is no shear and no veer.
//!
//! Sources: [`UniformInflow`] (no turbulence), [`SweptInflow`] over any [`FluctuationField`]: a Mann
//! box ([`TurbulenceBox`], periodic and trilinear), or the seeded [`WhiteNoiseField`]. Every source is a pure
//! function of position and time, so one instance behind an `Arc` drives any number of farms (the
//! agent and baseline farms of an environment) with bit-identical inflow.

use common::seeds::splitmix64;
use std::fmt::Debug;
use std::sync::Arc;

use crate::physics::turbulence::field::TurbulenceBox;

/// A frozen fluctuation field `(u′, v′, w′)` in m/s at box coordinates (m).
pub trait FluctuationField: Send + Sync + Debug {
    /// The fluctuation at box coordinates `box_m` (wrapped or extended as the field defines).
    fn fluctuation_ms(&self, box_m: [f64; 3]) -> [f64; 3];
}

/// An ambient wind source in the flow frame.
pub trait InflowField: Send + Sync + Debug {
    /// The mean wind speed `U` along flow-frame x, m/s.
    fn mean_speed_ms(&self) -> f64;

    /// The ambient wind `(U + u′, v′, w′)` at flow-frame point `p_m` and time `t_s`, m/s.
    fn wind_ms(&self, p_m: [f64; 3], t_s: f64) -> [f64; 3];
}

/// Uniform wind `(U, 0, 0)` without turbulence (the steady case of docs/physics/dwm.md,
/// "Reference figures").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformInflow {
    /// Mean wind speed, m/s.
    pub ws_ms: f64,
}

impl InflowField for UniformInflow {
    fn mean_speed_ms(&self) -> f64 {
        self.ws_ms
    }

    fn wind_ms(&self, _p_m: [f64; 3], _t_s: f64) -> [f64; 3] {
        [self.ws_ms, 0.0, 0.0]
    }
}

/// A frozen fluctuation field swept through the farm at the mean wind speed (Taylor;
/// docs/physics/mann-boxes.md, "Sweeping through the farm").
#[derive(Debug, Clone)]
pub struct SweptInflow {
    ws_ms: f64,
    field: Arc<dyn FluctuationField>,
}

impl SweptInflow {
    /// Sweeps `field` with mean wind `ws_ms`.
    pub fn new(ws_ms: f64, field: Arc<dyn FluctuationField>) -> Self {
        Self { ws_ms, field }
    }
}

impl InflowField for SweptInflow {
    fn mean_speed_ms(&self) -> f64 {
        self.ws_ms
    }

    fn wind_ms(&self, p_m: [f64; 3], t_s: f64) -> [f64; 3] {
        let [u, v, w] = self
            .field
            .fluctuation_ms([p_m[0] - self.ws_ms * t_s, p_m[1], p_m[2]]);
        [self.ws_ms + u, v, w]
    }
}

/// Seeded white noise: independent normal `(u′, v′, w′)` of standard deviation `σ` in each cell of
/// a regular lattice (nearest-cell value), from a counter-based hash, so it is a pure function of
/// the seed and the cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WhiteNoiseField {
    /// Seed of the noise.
    pub seed: u64,
    /// Standard deviation of each component, m/s.
    pub sigma_ms: f64,
    /// Cell size along (x, y, z), m.
    pub cell_m: [f64; 3],
}

/// A uniform number in (0, 1] from a hash.
fn unit_open(h: u64) -> f64 {
    ((h >> 11) as f64 + 1.0) / (1u64 << 53) as f64
}

impl FluctuationField for WhiteNoiseField {
    fn fluctuation_ms(&self, box_m: [f64; 3]) -> [f64; 3] {
        let mut key = splitmix64(self.seed);
        for (c, cell) in box_m.iter().zip(self.cell_m) {
            key = splitmix64(key ^ ((c / cell).floor() as i64 as u64));
        }
        // Box–Muller: two pairs of uniforms give (at least) three normals.
        let normals = |stream: u64| {
            let (h1, h2) = (
                splitmix64(key ^ stream),
                splitmix64(key ^ stream.rotate_left(17)),
            );
            let radius = (-2.0 * unit_open(h1).ln()).sqrt();
            let angle = 2.0 * std::f64::consts::PI * unit_open(h2);
            (radius * angle.cos(), radius * angle.sin())
        };
        let (a, b) = normals(1);
        let (c, _) = normals(2);
        [a, b, c].map(|n| self.sigma_ms * n)
    }
}

impl FluctuationField for TurbulenceBox {
    fn fluctuation_ms(&self, box_m: [f64; 3]) -> [f64; 3] {
        self.velocity_at(box_m[0], box_m[1], box_m[2])
            .map(f64::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_inflow_has_no_fluctuation() {
        let inflow = UniformInflow { ws_ms: 9.0 };
        assert_eq!(inflow.wind_ms([10.0, -3.0, 119.0], 55.0), [9.0, 0.0, 0.0]);
    }

    #[test]
    fn white_noise_has_the_requested_statistics_and_is_frozen() {
        let field = WhiteNoiseField {
            seed: 3,
            sigma_ms: 0.5,
            cell_m: [10.0, 20.0, 20.0],
        };
        let n = 20_000;
        let samples: Vec<[f64; 3]> = (0..n)
            .map(|i| field.fluctuation_ms([10.0 * i as f64 + 5.0, 1.0, 100.0]))
            .collect();
        for c in 0..3 {
            let mean = samples.iter().map(|s| s[c]).sum::<f64>() / n as f64;
            let var = samples.iter().map(|s| (s[c] - mean).powi(2)).sum::<f64>() / n as f64;
            assert!(mean.abs() < 0.02, "mean {mean}");
            assert!((var.sqrt() - 0.5).abs() < 0.02, "std {}", var.sqrt());
        }
        let inflow = SweptInflow::new(10.0, Arc::new(field));
        // Taylor: the field seen at x + U t at time t equals the field at x at time 0.
        assert_eq!(
            inflow.wind_ms([100.0, 0.0, 90.0], 0.0),
            inflow.wind_ms([150.0, 0.0, 90.0], 5.0)
        );
        let other_seed = WhiteNoiseField { seed: 4, ..field };
        assert_ne!(
            field.fluctuation_ms([5.0, 1.0, 100.0]),
            other_seed.fluctuation_ms([5.0, 1.0, 100.0])
        );
    }
}
