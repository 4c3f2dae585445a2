//! Parameters of a Mann box: the tensor parameters `(ae, L, Γ)`, the grid `N, Δ`, the seed and the
//! TI scaling (docs/physics/mann-boxes.md, "Parameters" and "Scaling to the target TI").
//!
//! Defaults reproduce docs/physics/mann-boxes.md, "Parameters": `L = 33.6 m`, `Γ = 3.9`, initial
//! `ae = 0.1`, `N = (4096, 128, 32)`, `Δ = (D/20, D/10, D/10)` with the DTU 10 MW rotor diameter
//! `D = 178.3 m`, target `TI = 0.05` at `U = 10 m/s`, spectral scaling, low-wavenumber correction
//! on.

use serde::{Deserialize, Serialize};

use super::error::TurbulenceError;

/// Rotor diameter of the DTU 10 MW reference turbine, which sets the default grid spacing.
pub const ROTOR_DIAMETER_M: f64 = 178.3;

/// Parameters of the Mann (1994) spectral tensor (docs/physics/mann-boxes.md, "Spectral tensor").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MannParams {
    /// `αε^{2/3}` before scaling, in m^{4/3}/s²; arbitrary because the box is rescaled
    /// (docs/physics/mann-boxes.md, "Parameters").
    pub ae_initial: f64,
    /// Turbulence length scale `L` in metres.
    pub l_m: f64,
    /// Shear anisotropy `Γ` (0 gives isotropic turbulence).
    pub gamma: f64,
}

impl Default for MannParams {
    fn default() -> Self {
        Self {
            ae_initial: 0.1,
            l_m: 33.6,
            gamma: 3.9,
        }
    }
}

/// How the generated box is scaled to the target turbulence intensity (docs/physics/mann-boxes.md,
/// "Scaling to the target TI").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ScalingMethod {
    /// Scale to the theoretical σ_u of the resolvable k1 band (the reference behaviour).
    #[default]
    Spectral,
    /// Scale so that the sample standard deviation of `u'` equals `TI · U` exactly.
    SampleStd,
}

/// Everything that determines a box bit for bit: two equal specs give identical boxes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Seed of the complex normal noise.
    pub seed: u64,
    /// Grid points `(N1, N2, N3)` along x (with the wind), y (lateral) and z (up); N1 even.
    pub n: [usize; 3],
    /// Grid spacing `(Δx, Δy, Δz)` in metres.
    pub dx_m: [f64; 3],
    /// Tensor parameters.
    pub mann: MannParams,
    /// Target turbulence intensity `σ_u / U`.
    pub target_ti: f64,
    /// Mean wind speed `U` in m/s that the TI refers to.
    pub ws_ms: f64,
    /// TI scaling method.
    pub scaling: ScalingMethod,
    /// Mann (1998) eq. 47 correction of the lowest wavenumbers (docs/physics/mann-boxes.md,
    /// "Low-wavenumber correction"); on by default.
    pub low_wavenumber_correction: bool,
}

impl Default for BoxSpec {
    fn default() -> Self {
        Self {
            seed: 1,
            n: [4096, 128, 32],
            dx_m: [
                ROTOR_DIAMETER_M / 20.0,
                ROTOR_DIAMETER_M / 10.0,
                ROTOR_DIAMETER_M / 10.0,
            ],
            mann: MannParams::default(),
            target_ti: 0.05,
            ws_ms: 10.0,
            scaling: ScalingMethod::Spectral,
            low_wavenumber_correction: true,
        }
    }
}

impl BoxSpec {
    /// Box lengths `Li = Ni Δi` in metres.
    pub fn lengths_m(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| self.n[i] as f64 * self.dx_m[i])
    }

    /// Target standard deviation of `u'` in m/s, `TI · U`.
    pub fn target_sigma_ms(&self) -> f64 {
        self.target_ti * self.ws_ms
    }

    /// Checks that the spec describes a box that can be generated; the error names the field.
    pub fn validate(&self) -> Result<(), TurbulenceError> {
        let invalid = |field: &str, reason: String| TurbulenceError::Spec {
            field: field.to_string(),
            reason,
        };
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(
                    field,
                    format!("must be positive and finite, got {v}"),
                ))
            }
        };
        if !self.n.iter().all(|&n| n >= 2) {
            return Err(invalid(
                "n",
                format!("must have at least 2 points per axis, got {:?}", self.n),
            ));
        }
        if !self.n[0].is_multiple_of(2) {
            return Err(invalid(
                "n[0]",
                format!("must be even (real FFT along x), got {}", self.n[0]),
            ));
        }
        for (i, &d) in self.dx_m.iter().enumerate() {
            positive(&format!("dx_m[{i}]"), d)?;
        }
        positive("mann.ae_initial", self.mann.ae_initial)?;
        positive("mann.l_m", self.mann.l_m)?;
        if !(self.mann.gamma.is_finite() && self.mann.gamma >= 0.0) {
            return Err(invalid(
                "mann.gamma",
                format!("must be >= 0, got {}", self.mann.gamma),
            ));
        }
        positive("target_ti", self.target_ti)?;
        positive("ws_ms", self.ws_ms)?;
        Ok(())
    }
}
