//! Jiménez wake deflection (Jiménez et al. 2010), as docs/physics/steady-wake.md
//! ("Jiménez deflection") evaluates it.
//!
//! A source with yaw `γ` and yawed thrust coefficient `Ct` skews its wake by
//! `θ(x') = θ₀ / (1 + β x'/D)²` with `θ₀ = (Ct/2) cos²γ sin γ` and `β = 0.1`; the lateral deflection
//! at `dw` downstream is `δ(dw) = ∫₀^{dw} tan θ(x') dx'`, integrated with the trapezoid rule on the
//! 20 points `x'_q = dw (10^{1.1 q} − 1)/(10^{1.1} − 1)`, `q = 0…1`. The wake centre sits at
//! `y = −δ`, so positive yaw deflects the wake to negative flow-frame y.
//!
//! The integration points depend only on `dw`, so a farm precomputes one [`DeflectionPath`] per
//! turbine pair and wind direction, and each evaluation costs 20 tangents.

/// Number of trapezoid points of the deflection integral.
pub const JIMENEZ_POINTS: usize = 20;

/// The Jiménez deflection model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JimenezDeflection {
    /// Decay rate of the skew angle per diameter (`β`).
    pub beta: f64,
}

impl Default for JimenezDeflection {
    fn default() -> Self {
        Self { beta: 0.1 }
    }
}

/// The precomputed integration rule of the deflection integral over `[0, dw]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeflectionPath {
    /// Skew decay `1/(1 + β x'_q/D)²` at each point.
    decay: [f64; JIMENEZ_POINTS],
    /// Trapezoid weight of each point, m.
    weight_m: [f64; JIMENEZ_POINTS],
}

impl JimenezDeflection {
    /// The initial skew angle `θ₀ = (Ct/2) cos²γ sin γ` of a source (radians).
    pub fn skew_rad(ct: f64, yaw_rad: f64) -> f64 {
        let (sin_yaw, cos_yaw) = yaw_rad.sin_cos();
        0.5 * ct * cos_yaw * cos_yaw * sin_yaw
    }

    /// The integration rule for a downstream distance `dw_m ≥ 0` behind a rotor of `diameter_m`.
    pub fn path(&self, dw_m: f64, diameter_m: f64) -> DeflectionPath {
        let last = (JIMENEZ_POINTS - 1) as f64;
        let scale = 10f64.powf(1.1) - 1.0;
        let x_m: [f64; JIMENEZ_POINTS] =
            std::array::from_fn(|q| dw_m * (10f64.powf(1.1 * q as f64 / last) - 1.0) / scale);
        let decay = x_m.map(|x| (1.0 + self.beta * x / diameter_m).powi(-2));
        let weight_m = std::array::from_fn(|q| {
            let left = if q == 0 { x_m[0] } else { x_m[q - 1] };
            let right = if q == JIMENEZ_POINTS - 1 {
                x_m[q]
            } else {
                x_m[q + 1]
            };
            0.5 * (right - left)
        });
        DeflectionPath { decay, weight_m }
    }
}

impl DeflectionPath {
    /// The deflection `δ` (m) for a source of initial skew `skew_rad`.
    pub fn deflection_m(&self, skew_rad: f64) -> f64 {
        if skew_rad == 0.0 {
            return 0.0;
        }
        self.decay
            .iter()
            .zip(&self.weight_m)
            .map(|(decay, weight)| weight * (skew_rad * decay).tan())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deflection_matches_the_closed_form_for_small_angles() {
        // For small θ₀, tan θ ≈ θ and ∫₀^{dw} θ₀/(1+βx/D)² dx = θ₀ dw / (1 + β dw/D).
        let model = JimenezDeflection::default();
        let (d, dw) = (178.3, 5.0 * 178.3);
        let skew = 1e-4;
        let exact = skew * dw / (1.0 + model.beta * dw / d);
        let delta = model.path(dw, d).deflection_m(skew);
        assert!((delta / exact - 1.0).abs() < 5e-3, "{delta} vs {exact}");
        assert_eq!(model.path(dw, d).deflection_m(0.0), 0.0);
        // Positive yaw gives positive δ (wake centre at −δ), and δ is odd in yaw.
        let skew20 = JimenezDeflection::skew_rad(0.7, 20f64.to_radians());
        let path = model.path(dw, d);
        assert!(path.deflection_m(skew20) > 0.0);
        assert_eq!(path.deflection_m(-skew20), -path.deflection_m(skew20));
    }
}
