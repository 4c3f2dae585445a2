//! Serial-Refine yaw optimisation, the project default (docs/physics/serial-refine.md,
//! "Project Serial-Refine (default)").
//!
//! Starting from `γ = 0` and `P* = P_farm(0)`, each pass `s = 1…n_pass` sweeps the turbines
//! upstream first; turbine t tries `γ_t + o_k` for the offsets `o = linspace(−Y_s, Y_s, n_y)`, the
//! other yaws held, and keeps the best candidate only if it is **strictly** better than `P*`. The
//! range starts at `Y_1 = 30°` and halves every pass. Candidates are not clipped during the passes;
//! the result is clipped to `±clip_deg` at the end, with a warning if that changed anything.
//!
//! The zero offset reproduces the current yaws, whose power is `P*`, so it can never be a strict
//! improvement and is not evaluated: a pass costs `(n_y − 1)` evaluations per turbine.

/// Serial-Refine settings (defaults: 8 passes × 9 points, ±30°, clip at ±30°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SerialRefine {
    /// Number of passes `n_pass`.
    pub passes: usize,
    /// Candidates per turbine and pass `n_y` (at least 2).
    pub points: usize,
    /// Half-width `Y_1` of the first pass's offsets, degrees.
    pub range_deg: f64,
    /// The final yaws are clipped to `[−clip_deg, clip_deg]`.
    pub clip_deg: f64,
}

impl Default for SerialRefine {
    fn default() -> Self {
        Self {
            passes: 8,
            points: 9,
            range_deg: 30.0,
            clip_deg: 30.0,
        }
    }
}

impl SerialRefine {
    /// Optimises the yaws (degrees, index order) of a farm of `order.len()` turbines visited in
    /// `order` (upstream first), maximising `farm_power_w(yaw_deg)`.
    pub fn optimise(
        &self,
        order: &[usize],
        mut farm_power_w: impl FnMut(&[f64]) -> f64,
    ) -> Vec<f64> {
        assert!(
            self.points >= 2,
            "Serial-Refine needs at least 2 points per sweep"
        );
        let mut yaw_deg = vec![0.0; order.len()];
        let mut best_w = farm_power_w(&yaw_deg);
        let mut range_deg = self.range_deg;
        let last = (self.points - 1) as f64;
        for _ in 0..self.passes {
            for &turbine in order {
                let current_deg = yaw_deg[turbine];
                let mut candidate = (f64::NEG_INFINITY, current_deg);
                for k in 0..self.points {
                    let offset_deg = range_deg * (2.0 * k as f64 / last - 1.0);
                    if offset_deg == 0.0 {
                        continue;
                    }
                    yaw_deg[turbine] = current_deg + offset_deg;
                    let power_w = farm_power_w(&yaw_deg);
                    if power_w > candidate.0 {
                        candidate = (power_w, yaw_deg[turbine]);
                    }
                }
                if candidate.0 > best_w {
                    best_w = candidate.0;
                    yaw_deg[turbine] = candidate.1;
                } else {
                    yaw_deg[turbine] = current_deg;
                }
            }
            range_deg *= 0.5;
        }
        clip_with_warning(&mut yaw_deg, -self.clip_deg, self.clip_deg);
        yaw_deg
    }
}

/// Clippings so far in this process; only the first is a warning, so that a LUT build over
/// thousands of cases does not flood the log (the rest are logged at debug level).
static CLIPPINGS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Clips every yaw into `[lower_deg, upper_deg]`, warning when one was outside.
pub fn clip_with_warning(yaw_deg: &mut [f64], lower_deg: f64, upper_deg: f64) {
    for (turbine, yaw) in yaw_deg.iter_mut().enumerate() {
        let clipped = yaw.clamp(lower_deg, upper_deg);
        if clipped != *yaw {
            let seen = CLIPPINGS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            if seen == 0 {
                tracing::warn!(
                    turbine,
                    yaw_deg = *yaw,
                    "optimal yaw outside [{lower_deg}°, {upper_deg}°], clipped to {clipped}° (later clippings are logged at debug level)"
                );
            } else {
                tracing::debug!(turbine, yaw_deg = *yaw, "optimal yaw clipped to {clipped}°");
            }
            *yaw = clipped;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_peak_of_a_smooth_objective_and_counts_evaluations() {
        let mut evaluations = 0;
        let yaw = SerialRefine::default().optimise(&[1, 0], |y| {
            evaluations += 1;
            -(y[0] - 12.34).powi(2) - (y[1] + 5.0).powi(2)
        });
        assert!(
            (yaw[0] - 12.34).abs() < 0.06 && (yaw[1] + 5.0).abs() < 0.06,
            "{yaw:?}"
        );
        assert_eq!(evaluations, 1 + 8 * 2 * 8);
    }

    #[test]
    fn keeps_zero_without_strict_improvement_and_clips_at_the_end() {
        let flat = SerialRefine::default().optimise(&[0, 1], |_| 1.0);
        assert_eq!(flat, vec![0.0, 0.0]);
        // An optimum beyond the range is reached during the passes, then clipped to 30°.
        let yaw = SerialRefine::default().optimise(&[0], |y| y[0]);
        assert_eq!(yaw, vec![30.0]);
    }
}
