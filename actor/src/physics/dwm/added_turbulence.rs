//! Wake-added turbulence (docs/physics/dwm.md, "Added turbulence"; IEC 61400-1 Annex E style; on by
//! default).
//!
//! Each source turbine i adds `T_i(P, t) ∘ u_s (k_m1 |d̂| + k_m2 |∂U/∂ρ|)` to its deficit vector,
//! with `k_m1 = 0.6`, `k_m2 = 0.35`, `d̂` the normalised deficit vector (componentwise absolute
//! value) and `∂U/∂ρ` the normalised radial gradient, both blended between the bracketing particles
//! like the deficit itself. `T_i` is a frozen isotropic Mann field (`ae = 1`, `L = D/16`, `Γ = 0`,
//! unit u standard deviation) swept with the mean wind, shifted per turbine by a random whole
//! number of grid cells (0…127 per axis, fixed seed). It is zero-mean and does not feed back into
//! wake recovery. The field is scaled by `u_s` so that `k_m1 |d̂|` acts as a turbulence intensity.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::inflow::FluctuationField;

/// Weight of the deficit magnitude.
pub const KM1: f64 = 0.6;
/// Weight of the radial shear.
pub const KM2: f64 = 0.35;
/// Grid points per axis of the added-turbulence box; offsets are drawn from `0..BOX_POINTS`.
pub const BOX_POINTS: usize = 128;
/// Seed of the per-turbine grid offsets.
pub const OFFSET_SEED: u64 = 0x5EED_0FF5;

/// The normalised amplitude `k_m1 |d̂| + k_m2 |∂U/∂ρ|` of one particle's added turbulence.
pub fn amplitude(d_hat: [f64; 3], du_drho: f64) -> [f64; 3] {
    d_hat.map(|d| KM1 * d.abs() + KM2 * du_drho.abs())
}

/// The added-turbulence fields of a farm's turbines: one shared unit field, one offset per turbine.
#[derive(Debug, Clone)]
pub struct AddedTurbulence {
    field: Arc<dyn FluctuationField>,
    offsets_m: Vec<[f64; 3]>,
    ws_ms: f64,
}

impl AddedTurbulence {
    /// Fields for `n_turbines` turbines from the unit-variance `field` of grid spacing `dx_m`,
    /// advected at `ws_ms`.
    pub fn new(
        field: Arc<dyn FluctuationField>,
        dx_m: [f64; 3],
        n_turbines: usize,
        ws_ms: f64,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(OFFSET_SEED);
        let offsets_m = (0..n_turbines)
            .map(|_| dx_m.map(|d| rng.gen_range(0..BOX_POINTS) as f64 * d))
            .collect();
        Self {
            field,
            offsets_m,
            ws_ms,
        }
    }

    /// `T_i(P, t)` for source turbine `turbine`, dimensionless (unit standard deviation).
    pub fn sample(&self, turbine: usize, p_m: [f64; 3], t_s: f64) -> [f64; 3] {
        let o = self.offsets_m[turbine];
        self.field.fluctuation_ms([
            p_m[0] - self.ws_ms * t_s + o[0],
            p_m[1] + o[1],
            p_m[2] + o[2],
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::super::inflow::WhiteNoiseField;
    use super::*;

    #[test]
    fn amplitude_combines_deficit_and_shear() {
        let a = amplitude([0.5, -0.1, 0.0], -2.0);
        assert_eq!(a, [0.6 * 0.5 + 0.7, 0.6 * 0.1 + 0.7, 0.7]);
    }

    #[test]
    fn turbines_see_shifted_copies_of_one_field() {
        let field = WhiteNoiseField {
            seed: 1,
            sigma_ms: 1.0,
            cell_m: [9.0, 18.0, 18.0],
        };
        let added = AddedTurbulence::new(Arc::new(field), [9.0, 18.0, 18.0], 4, 10.0);
        let p = [100.0, 0.0, 119.0];
        assert_ne!(added.sample(0, p, 0.0), added.sample(1, p, 0.0));
        assert_eq!(
            added.sample(2, p, 0.0),
            added.sample(2, [150.0, 0.0, 119.0], 5.0)
        );
    }
}
