//! Downstream marching of Ainslie profiles (docs/physics/dwm.md, "Eddy viscosity" and "Marching"),
//! several profiles at once.
//!
//! * **Eddy viscosity** `ν(x) = F1(x) k1 TI + F2(x) k2 W (1 − min U)`, `k1 = 0.07`, `k2 = 0.008`, x in
//!   R: `F1 = x/4` below 4 R, else 1; `F2 = 0.0625` below 4; `0.025x − 0.0375` on [4, 12);
//!   `0.00105(x−12)³ + 0.025x − 0.0375` on [12, 20); 1 beyond. `W` is the wake half-width: the
//!   largest annulus mid-radius whose cumulative deficit `Σ (1 − U_{j+1})(r_{j+1}² − r_j²)` is
//!   still below 95 % of the total (0 without deficit).
//! * **Implicit step** of length h from U to U′ (ν at the new distance, U and V old):
//!   interior `[−V_j/(2Δr) + ν/(2r_jΔr) − ν/Δr²] U′_{j−1} + [U_j/h + 2ν/Δr²] U′_j
//!   + [V_j/(2Δr) − ν/(2r_jΔr) − ν/Δr²] U′_{j+1} = U_j²/h`; centre
//!   `[U_0/h + 2ν/Δr²] U′_0 − [2ν/Δr²] U′_1 = U_0²/h`; edge `U′_N = U_N`. Thomas algorithm.
//!   Continuity: `V′_j = −(Δr/(2r_j)) Σ_{m=1..j} (r_m G_m + r_{m−1} G_{m−1})`, `G = (U′ − U)/h`.
//!
//! [`MarchLanes`] holds `L` profiles side by side (node-major, lane-minor) and steps them
//! together, so that the serial Thomas recurrences of independent profiles overlap and vectorise.
//! Each lane does exactly the arithmetic a single profile would: results do not depend on `L` or
//! on which profiles share a batch. [`Ainslie::march_to`] marches one profile as a lane of one; it
//! lives here, beside the marching it uses, so that the model itself does not depend on this module.

use super::ainslie::{Ainslie, Profile, DR, N_R};

const K1: f64 = 0.07;
const K2: f64 = 0.008;
/// A profile within this distance (in R) of its target counts as arrived.
const LANDED_R: f64 = 1e-9;

/// Radius of grid node `j`, in R.
fn node_r(j: usize) -> f64 {
    j as f64 * DR
}

/// The distance factors `(F1, F2)` of the eddy viscosity at travel distance `x_r` (in R).
pub fn distance_factors(x_r: f64) -> (f64, f64) {
    let f1 = if x_r < 4.0 { x_r / 4.0 } else { 1.0 };
    let f2 = if x_r < 4.0 {
        0.0625
    } else if x_r < 12.0 {
        0.025 * x_r - 0.0375
    } else if x_r < 20.0 {
        0.00105 * (x_r - 12.0).powi(3) + 0.025 * x_r - 0.0375
    } else {
        1.0
    };
    (f1, f2)
}

impl Ainslie {
    /// Marches `profile` from its current travel distance to `target_r` (in R) in steps of the
    /// model's step, the last one shortened to land on the target (docs/physics/dwm.md,
    /// "Marching"). No-op if the profile is already there.
    pub fn march_to(&self, profile: &mut Profile, target_r: f64) {
        let mut lane = MarchLanes::<1>::default();
        lane.push(profile, target_r);
        lane.march(self);
        lane.store(0, profile);
    }
}

/// Up to `L` profiles marched together.
#[derive(Debug, Clone)]
pub struct MarchLanes<const L: usize> {
    u: [[f64; L]; N_R],
    v: [[f64; L]; N_R],
    s_r: [f64; L],
    target_r: [f64; L],
    len: usize,
}

impl<const L: usize> Default for MarchLanes<L> {
    fn default() -> Self {
        Self {
            u: [[1.0; L]; N_R],
            v: [[0.0; L]; N_R],
            s_r: [0.0; L],
            target_r: [0.0; L],
            len: 0,
        }
    }
}

impl<const L: usize> MarchLanes<L> {
    /// Number of profiles loaded.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no profile is loaded.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether all `L` lanes are loaded.
    pub fn is_full(&self) -> bool {
        self.len == L
    }

    /// Loads `profile` into the next lane, to be marched to `target_r` (in R); returns the lane.
    pub fn push(&mut self, profile: &Profile, target_r: f64) -> usize {
        let l = self.len;
        assert!(l < L, "march lanes are full");
        for j in 0..N_R {
            self.u[j][l] = profile.u[j];
            self.v[j][l] = profile.v[j];
        }
        self.s_r[l] = profile.s_r;
        self.target_r[l] = target_r;
        self.len += 1;
        l
    }

    /// Copies lane `l` back into `profile`.
    pub fn store(&self, l: usize, profile: &mut Profile) {
        for j in 0..N_R {
            profile.u[j] = self.u[j][l];
            profile.v[j] = self.v[j][l];
        }
        profile.s_r = self.s_r[l];
    }

    /// Empties the lanes (their contents stay, unused).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Marches every loaded profile to its target in steps of `model`'s step, the last one of each
    /// shortened to land on its target. Profiles already at or past their target stay unchanged.
    ///
    /// On x86-64 CPUs with AVX2 the same code runs compiled for AVX2 (wider vectors; no fused
    /// multiply-add, so the results are bit-identical to the portable build).
    pub fn march(&mut self, model: &Ainslie) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, as checked just above.
            unsafe { self.march_avx2(model) };
            return;
        }
        self.march_portable(model);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn march_avx2(&mut self, model: &Ainslie) {
        self.march_portable(model);
    }

    #[inline(always)]
    fn march_portable(&mut self, model: &Ainslie) {
        let step_r = model.step_r();
        loop {
            let mut active = [false; L];
            let mut h = [step_r; L];
            for l in 0..self.len {
                let remaining = self.target_r[l] - self.s_r[l];
                if remaining > LANDED_R {
                    active[l] = true;
                    h[l] = step_r.min(remaining);
                }
            }
            if !active.contains(&true) {
                return;
            }
            let mut x_new = [0.0; L];
            for l in 0..L {
                x_new[l] = self.s_r[l] + h[l];
            }
            let nu = self.eddy_viscosity(model.ti(), &x_new);
            self.implicit_step(&h, &nu, &active);
            for l in 0..L {
                if active[l] {
                    self.s_r[l] = x_new[l];
                }
            }
        }
    }

    /// `ν` per lane at travel distances `x_r` for the current profiles.
    #[inline(always)]
    fn eddy_viscosity(&self, ti: f64, x_r: &[f64; L]) -> [f64; L] {
        let u = &self.u;
        let mut min_u = [f64::INFINITY; L];
        let mut total = [0.0; L];
        for j in 0..N_R - 1 {
            let area = node_r(j + 1) * node_r(j + 1) - node_r(j) * node_r(j);
            for l in 0..L {
                min_u[l] = min_u[l].min(u[j][l]);
                total[l] += (1.0 - u[j + 1][l]) * area;
            }
        }
        for l in 0..L {
            min_u[l] = min_u[l].min(u[N_R - 1][l]);
        }
        let mut width = [0.0; L];
        let mut cumulative = [0.0; L];
        for j in 0..N_R - 1 {
            let area = node_r(j + 1) * node_r(j + 1) - node_r(j) * node_r(j);
            let mid = 0.5 * (node_r(j) + node_r(j + 1));
            for l in 0..L {
                cumulative[l] += (1.0 - u[j + 1][l]) * area;
                if total[l] > 0.0 && cumulative[l] < 0.95 * total[l] {
                    width[l] = mid;
                }
            }
        }
        let mut nu = [0.0; L];
        for l in 0..L {
            let (f1, f2) = distance_factors(x_r[l]);
            nu[l] = f1 * K1 * ti + f2 * K2 * width[l] * (1.0 - min_u[l]);
        }
        nu
    }

    /// One implicit step of lengths `h` with viscosities `nu`, applied to the `active` lanes.
    #[inline(always)]
    fn implicit_step(&mut self, h: &[f64; L], nu: &[f64; L], active: &[bool; L]) {
        let n = N_R - 1; // unknowns j = 0..n-1; U′_n = U_n
        let (u, v) = (&self.u, &self.v);
        let inv_h = h.map(|h| 1.0 / h);
        let diff = nu.map(|nu| nu / (DR * DR));
        let mut c_prime = [[0.0; L]; N_R];
        let mut d_prime = [[0.0; L]; N_R];
        for l in 0..L {
            let inv = 1.0 / (u[0][l] * inv_h[l] + 2.0 * diff[l]);
            c_prime[0][l] = -2.0 * diff[l] * inv;
            d_prime[0][l] = u[0][l] * u[0][l] * inv_h[l] * inv;
        }
        let half_inv_dr = 0.5 / DR;
        // Row j's sub-diagonal, diagonal, super-diagonal and right-hand side for lane l.
        let row = |j: usize, l: usize, curvature: f64| {
            let conv = v[j][l] * half_inv_dr;
            let curv = nu[l] * curvature;
            let lower = -conv + curv - diff[l];
            let upper = conv - curv - diff[l];
            let diag = u[j][l] * inv_h[l] + 2.0 * diff[l];
            (lower, diag, upper, u[j][l] * u[j][l] * inv_h[l])
        };
        for j in 1..n - 1 {
            let curvature = 1.0 / (2.0 * node_r(j) * DR);
            for l in 0..L {
                let (lower, diag, upper, rhs) = row(j, l, curvature);
                let inv = 1.0 / (diag - lower * c_prime[j - 1][l]);
                c_prime[j][l] = upper * inv;
                d_prime[j][l] = (rhs - lower * d_prime[j - 1][l]) * inv;
            }
        }
        // The last unknown row carries the known edge value U′_n = U_n to the right-hand side.
        let j = n - 1;
        let curvature = 1.0 / (2.0 * node_r(j) * DR);
        for l in 0..L {
            let (lower, diag, upper, rhs) = row(j, l, curvature);
            let inv = 1.0 / (diag - lower * c_prime[j - 1][l]);
            d_prime[j][l] = (rhs - upper * u[n][l] - lower * d_prime[j - 1][l]) * inv;
        }
        let mut u_new = [[0.0; L]; N_R];
        u_new[n] = u[n];
        u_new[n - 1] = d_prime[n - 1];
        for j in (0..n - 1).rev() {
            for l in 0..L {
                u_new[j][l] = d_prime[j][l] - c_prime[j][l] * u_new[j + 1][l];
            }
        }
        let mut v_new = [[0.0; L]; N_R];
        let mut sum = [0.0; L];
        let mut prev = [0.0; L]; // r_0 G_0 = 0
        for j in 1..N_R {
            let r = node_r(j);
            let factor = -DR / (2.0 * r);
            for l in 0..L {
                let rg = r * (u_new[j][l] - u[j][l]) * inv_h[l];
                sum[l] += rg + prev[l];
                prev[l] = rg;
                v_new[j][l] = factor * sum[l];
            }
        }
        for j in 0..N_R {
            for l in 0..L {
                if active[l] {
                    self.u[j][l] = u_new[j][l];
                    self.v[j][l] = v_new[j][l];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batched_marching_equals_marching_one_by_one() {
        let model = Ainslie::new(0.06, 0.1);
        let starts = [0.2, 0.25, 0.3];
        let targets = [0.55, 3.3, 0.0];
        let mut lanes = MarchLanes::<4>::default();
        let mut singles = Vec::new();
        for (&a, &t) in starts.iter().zip(&targets) {
            let mut p = model.boundary_profile(a);
            lanes.push(&p, t);
            model.march_to(&mut p, t);
            singles.push(p);
        }
        lanes.march(&model);
        for (l, want) in singles.iter().enumerate() {
            let mut got = Profile::free_stream();
            lanes.store(l, &mut got);
            assert_eq!(&got, want, "lane {l}");
        }
        assert_eq!(singles[2].s_r, 0.0, "a profile at its target does not move");
    }

    #[test]
    fn distance_factors_are_continuous_at_the_breaks() {
        for x in [4.0, 12.0, 20.0] {
            let (a1, a2) = distance_factors(x - 1e-9);
            let (b1, b2) = distance_factors(x);
            assert!((a1 - b1).abs() < 1e-6 && (a2 - b2).abs() < 1e-3, "x = {x}");
        }
    }
}
