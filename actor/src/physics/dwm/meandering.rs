//! Wake meandering and self-induced deflection of particles (docs/physics/dwm.md,
//! "Meandering and self-induced drift").
//!
//! * **Low-pass filter.** The particle's lateral and vertical transport velocities follow the
//!   ambient point velocity through a first-order filter `v ← (1−α) v + α v_raw` with
//!   `ω = 2π f_c dt`, `α = cos ω − 1 + √(cos²ω − 4 cos ω + 3)`. The cut-off is `f_c = U/(4D)`
//!   (Lio et al. 2021) by default, `U/(2D)` (Larsen 2008) as an option, and may not exceed the
//!   Nyquist frequency `0.5/dt`.
//! * **Hill-vortex drift.** An emitted particle with centreline deficit `ΔU_w = u_s (1 − min U)`
//!   moves at `dx/dt = U − 0.4 ΔU_w cos γ_e`, `dy/dt = v − 0.4 ΔU_w sin γ_e`, `dz/dt = w`
//!   (explicit Euler over dt). This is the only wake-deflection mechanism: positive yaw drifts the
//!   wake towards −y.

use serde::{Deserialize, Serialize};

use super::error::DwmError;

/// Coefficient of the self-induced (Hill-vortex) velocity.
pub const SELF_INDUCED_FACTOR: f64 = 0.4;

/// The slowest streamwise transport speed a particle is given, m/s.
pub const MIN_TRANSPORT_MS: f64 = 1.0;

/// Choice of the meandering cut-off frequency.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CutoffRule {
    /// `f_c = U/(4D)` (Lio et al. 2021), the reference default.
    #[default]
    QuarterRotorPass,
    /// `f_c = U/(2D)` (Larsen et al. 2008).
    HalfRotorPass,
}

impl CutoffRule {
    /// The cut-off frequency in Hz for mean wind `u_ms` and rotor diameter `diameter_m`.
    pub fn frequency_hz(self, u_ms: f64, diameter_m: f64) -> f64 {
        match self {
            Self::QuarterRotorPass => u_ms / (4.0 * diameter_m),
            Self::HalfRotorPass => u_ms / (2.0 * diameter_m),
        }
    }
}

/// The filter coefficient `α(f_c, dt)`; errors if `f_c` exceeds the Nyquist frequency `0.5/dt`.
pub fn filter_alpha(cutoff_hz: f64, dt_s: f64) -> Result<f64, DwmError> {
    if !(cutoff_hz > 0.0 && dt_s > 0.0) {
        return Err(DwmError::Meandering(format!(
            "meandering filter needs a positive cut-off and step, got f_c = {cutoff_hz} Hz, dt = {dt_s} s"
        )));
    }
    if cutoff_hz > 0.5 / dt_s {
        return Err(DwmError::Meandering(format!(
            "meandering cut-off {cutoff_hz:.4} Hz exceeds the Nyquist frequency {:.4} Hz of dt = {dt_s} s",
            0.5 / dt_s
        )));
    }
    let c = (2.0 * std::f64::consts::PI * cutoff_hz * dt_s).cos();
    Ok(c - 1.0 + (c * c - 4.0 * c + 3.0).sqrt())
}

/// One filter update of a transport velocity component towards its raw ambient value.
pub fn low_pass(previous_ms: f64, raw_ms: f64, alpha: f64) -> f64 {
    (1.0 - alpha) * previous_ms + alpha * raw_ms
}

/// The self-induced velocity `(Δu, Δv)` (m/s, to be added to `(U, v)`) of a particle with
/// centreline deficit `deficit_ms` emitted at yaw `yaw_rad`.
pub fn self_induced_velocity(deficit_ms: f64, yaw_rad: f64) -> (f64, f64) {
    let speed = SELF_INDUCED_FACTOR * deficit_ms;
    (-speed * yaw_rad.cos(), -speed * yaw_rad.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_coefficients_match_the_reference_at_dt_5s() {
        let d = 178.3;
        for (u, want) in [(8.0, 0.2945), (10.0, 0.3518), (15.0, 0.4716)] {
            let fc = CutoffRule::QuarterRotorPass.frequency_hz(u, d);
            let alpha = filter_alpha(fc, 5.0).unwrap();
            assert!(
                (alpha - want).abs() < 5e-5,
                "U = {u}: α = {alpha}, want {want}"
            );
        }
    }

    #[test]
    fn larsen_cutoff_filters_less() {
        let d = 178.3;
        let quarter = filter_alpha(CutoffRule::QuarterRotorPass.frequency_hz(10.0, d), 5.0);
        let half = filter_alpha(CutoffRule::HalfRotorPass.frequency_hz(10.0, d), 5.0);
        assert!(half.unwrap() > quarter.unwrap());
    }

    #[test]
    fn cutoff_above_nyquist_is_an_error() {
        let err = filter_alpha(0.2, 5.0).unwrap_err().to_string();
        assert!(err.contains("Nyquist"), "{err}");
    }

    #[test]
    fn positive_yaw_drifts_towards_negative_y_and_slows_the_wake() {
        let (du, dv) = self_induced_velocity(2.0, 20f64.to_radians());
        assert!(dv < 0.0 && du < 0.0);
        assert!((du - (-0.8 * 20f64.to_radians().cos())).abs() < 1e-12);
        assert_eq!(low_pass(1.0, 3.0, 0.25), 1.5);
    }
}
