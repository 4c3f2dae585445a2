//! The FLORIS `YawOptimizationSR` variant of Serial-Refine (Fleming et al. 2022;
//! docs/physics/serial-refine.md, "FLORIS variant"), offered as an option.
//!
//! Yaws are bounded to `[lower, upper]` (default `[0°, 25°]`, single-sided) and start at 0 (clipped
//! into the bounds). Pass 1 evaluates `linspace(lb, ub, N₁)` for each turbine in turn, upstream first,
//! the others held at their current best. Later passes refine only the turbines whose yaw improved
//! in the previous pass: the bounds become `γ* ± Δ/2` (Δ the turbine's previous grid spacing,
//! clipped to the limits) and the pass evaluates `linspace(lb, ub, N_p + 1)` without its middle point,
//! which is `γ*` itself. `N_p` must be even for the later passes (default `[5, 4]`). Only strict
//! improvements of farm power are accepted.

use super::error::OptimizeError;

/// FLORIS Serial-Refine settings.
#[derive(Debug, Clone, PartialEq)]
pub struct FlorisSerialRefine {
    /// Lower yaw bound, degrees.
    pub lower_deg: f64,
    /// Upper yaw bound, degrees.
    pub upper_deg: f64,
    /// Points of each pass (`Ny_passes`).
    pub points_per_pass: Vec<usize>,
}

impl Default for FlorisSerialRefine {
    fn default() -> Self {
        Self {
            lower_deg: 0.0,
            upper_deg: 25.0,
            points_per_pass: vec![5, 4],
        }
    }
}

impl FlorisSerialRefine {
    /// Checks the settings: a first pass of at least 2 points, even later passes, ordered bounds.
    pub fn validate(&self) -> Result<(), OptimizeError> {
        let invalid = |reason: String| Err(OptimizeError::FlorisSettings(reason));
        match self.points_per_pass.split_first() {
            None => return invalid("at least one pass is needed".into()),
            Some((&first, rest)) => {
                if first < 2 {
                    return invalid(format!(
                        "the first pass needs at least 2 points, got {first}"
                    ));
                }
                if let Some(bad) = rest.iter().find(|&&n| n < 2 || n % 2 == 1) {
                    return invalid(format!(
                        "later passes need an even number of points ≥ 2, got {bad}"
                    ));
                }
            }
        }
        if self.lower_deg.is_nan() || self.upper_deg.is_nan() || self.lower_deg >= self.upper_deg {
            return invalid(format!(
                "bounds [{}, {}] are not ordered",
                self.lower_deg, self.upper_deg
            ));
        }
        Ok(())
    }

    /// Optimises the yaws (degrees, index order) of the turbines visited in `order`, maximising
    /// `farm_power_w(yaw_deg)`. Panics on settings that [`FlorisSerialRefine::validate`] rejects.
    pub fn optimise(
        &self,
        order: &[usize],
        mut farm_power_w: impl FnMut(&[f64]) -> f64,
    ) -> Vec<f64> {
        if let Err(reason) = self.validate() {
            panic!("invalid FLORIS Serial-Refine settings: {reason}");
        }
        let n = order.len();
        let start_deg = 0f64.clamp(self.lower_deg, self.upper_deg);
        let mut yaw_deg = vec![start_deg; n];
        let mut best_w = farm_power_w(&yaw_deg);
        let mut bounds = vec![(self.lower_deg, self.upper_deg); n];
        let mut refine = vec![true; n];
        for (pass, &points) in self.points_per_pass.iter().enumerate() {
            for &turbine in order {
                if !refine[turbine] {
                    continue;
                }
                let (lb, ub) = bounds[turbine];
                let current_deg = yaw_deg[turbine];
                let grid_points = if pass == 0 { points } else { points + 1 };
                let spacing_deg = (ub - lb) / (grid_points - 1) as f64;
                let mut candidate = (f64::NEG_INFINITY, current_deg);
                for k in 0..grid_points {
                    let yaw = lb + spacing_deg * k as f64;
                    if (pass > 0 && 2 * k == points) || yaw == current_deg {
                        continue;
                    }
                    yaw_deg[turbine] = yaw;
                    let power_w = farm_power_w(&yaw_deg);
                    if power_w > candidate.0 {
                        candidate = (power_w, yaw);
                    }
                }
                refine[turbine] = candidate.0 > best_w;
                if refine[turbine] {
                    best_w = candidate.0;
                    yaw_deg[turbine] = candidate.1;
                } else {
                    yaw_deg[turbine] = current_deg;
                }
                let centre = yaw_deg[turbine];
                bounds[turbine] = (
                    (centre - 0.5 * spacing_deg).max(self.lower_deg),
                    (centre + 0.5 * spacing_deg).min(self.upper_deg),
                );
            }
        }
        yaw_deg
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_passes_refine_around_the_first_grid() {
        // Peak at 8°: pass 1 (0, 6.25, 12.5, 18.75, 25) picks 6.25; pass 2 tries
        // linspace(3.125, 9.375, 5) without 6.25 and picks 7.8125.
        let mut evaluations = 0;
        let yaw = FlorisSerialRefine::default().optimise(&[0], |y| {
            evaluations += 1;
            -(y[0] - 8.0).powi(2)
        });
        assert_eq!(yaw, vec![7.8125]);
        assert_eq!(evaluations, 1 + 4 + 4);
    }

    #[test]
    fn unimproved_turbines_are_not_refined_and_bounds_hold() {
        let mut evaluations = 0;
        let yaw = FlorisSerialRefine::default().optimise(&[0, 1], |y| {
            evaluations += 1;
            -y[0] - (y[1] - 40.0).powi(2)
        });
        assert_eq!(yaw, vec![0.0, 25.0]);
        // Turbine 0: 4 candidates in pass 1 only. Turbine 1: 4, then 3, because its clipped
        // second grid [21.875°, 25°] ends at its current 25°.
        assert_eq!(evaluations, 1 + 4 + 4 + 3);
        let bad = FlorisSerialRefine {
            points_per_pass: vec![5, 3],
            ..Default::default()
        };
        assert!(bad.validate().is_err());
    }
}
