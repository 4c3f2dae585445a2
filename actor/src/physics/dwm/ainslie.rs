//! Quasi-steady axisymmetric wake deficit: Ainslie eddy-viscosity model with the Madsen boundary
//! condition (docs/physics/dwm.md, "Ainslie deficit profile").
//!
//! Lengths are in rotor radii R, velocities normalised by the particle's scale `u_s`. The profile
//! lives on the regular grid `r_j = j Δr`, `Δr = 0.06`, `j = 0…50` (r = 0…3).
//!
//! * **Radial induction** `a(ρ) = â F_tip(ρ) F_root(ρ)` for ρ ≤ 1, with
//!   `F_tip = (2/π) arccos(exp(−(B/2)√(1+λ²)(1−ρ)))` (B = 3, λ = 7),
//!   `F_root = 1 − exp(−a_r (ρ/δ)^{b_r})` (`a_r = 1.256`, `δ = 0.1`, `b_r = (e^{a_r} − 1)/a_r`) and
//!   `â = a_mean / (2∫₀¹ F_tip F_root ρ dρ)`, the integral taken once on a fine trapezoid.
//! * **Expanded wake (Madsen 2010).** `a` clipped to ±0.47; `a_ave = 2∫₀¹ ρ a dρ` (100-point
//!   trapezoid, `a` interpolated from the grid), `f_w = 1 − 0.45 a_ave²`,
//!   `r*_{j+1} = √((1−a_j)/(1−2a_j)(r_{j+1}² − r_j²) + r*_j²)` scaled by `f_w`, `U(r*_j) = 1 − 2a_j`
//!   interpolated back onto the grid, `V = 0`.
//! * **Downstream evolution** by implicit marching of the thin-shear-layer equation
//!   `U ∂U/∂x + V ∂U/∂r = (1/r) ∂/∂r(ν r ∂U/∂r)` with the Madsen eddy viscosity: see
//!   [`super::marching`], which also gives [`Ainslie`] its `march_to`.

/// Number of radial grid nodes.
pub const N_R: usize = 51;
/// Radial grid spacing, in R.
pub const DR: f64 = 0.06;
/// Outer edge of the radial grid, in R: no deficit beyond it.
pub const R_MAX: f64 = DR * (N_R - 1) as f64;

const TIP_BLADES: f64 = 3.0;
const TIP_SPEED_RATIO: f64 = 7.0;
const ROOT_A: f64 = 1.256;
const ROOT_DELTA: f64 = 0.1;
const INDUCTION_CLIP: f64 = 0.47;
/// Points of the fine trapezoid for the normalising integral of the induction shape.
const SHAPE_INTEGRAL_POINTS: usize = 20_001;
/// Points of the trapezoid for the rotor-averaged induction of the expanded-wake condition.
const A_AVE_POINTS: usize = 100;

/// A normalised axisymmetric deficit profile and the travel distance it has been evolved to.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Axial velocity `U(r_j)/u_s`.
    pub u: [f64; N_R],
    /// Radial velocity `V(r_j)/u_s`.
    pub v: [f64; N_R],
    /// Travel distance the profile has been marched to, in R.
    pub s_r: f64,
}

/// One evaluation of a profile at a radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileSample {
    /// Normalised axial velocity `U(ρ)`.
    pub u: f64,
    /// Normalised radial velocity `V(ρ)`.
    pub v: f64,
    /// Radial gradient `∂U/∂ρ` of the linear interpolant (per R).
    pub du_drho: f64,
}

impl Profile {
    /// Undisturbed flow (`U = 1`, `V = 0`) at the rotor plane.
    pub fn free_stream() -> Self {
        Self {
            u: [1.0; N_R],
            v: [0.0; N_R],
            s_r: 0.0,
        }
    }

    /// The smallest axial velocity of the profile.
    pub fn min_u(&self) -> f64 {
        self.u.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// `U`, `V` and `∂U/∂ρ` at radius `rho_r` (in R), linear in r; free stream from `R_MAX` on.
    pub fn sample(&self, rho_r: f64) -> ProfileSample {
        if rho_r >= R_MAX {
            return ProfileSample {
                u: 1.0,
                v: 0.0,
                du_drho: 0.0,
            };
        }
        let pos = rho_r / DR;
        let j = (pos as usize).min(N_R - 2);
        let w = pos - j as f64;
        let du = self.u[j + 1] - self.u[j];
        ProfileSample {
            u: self.u[j] + w * du,
            v: self.v[j] + w * (self.v[j + 1] - self.v[j]),
            du_drho: du / DR,
        }
    }
}

/// Radius of grid node `j`, in R.
fn node_r(j: usize) -> f64 {
    j as f64 * DR
}

fn tip_correction(rho: f64) -> f64 {
    let k = 0.5 * TIP_BLADES * (1.0 + TIP_SPEED_RATIO * TIP_SPEED_RATIO).sqrt();
    (2.0 / std::f64::consts::PI) * (-k * (1.0 - rho)).exp().min(1.0).acos()
}

fn root_correction(rho: f64) -> f64 {
    let b = (ROOT_A.exp() - 1.0) / ROOT_A;
    1.0 - (-ROOT_A * (rho / ROOT_DELTA).powf(b)).exp()
}

/// `F_tip F_root` at ρ (in R) on the rotor, 0 beyond it.
fn induction_shape(rho: f64) -> f64 {
    if rho > 1.0 {
        0.0
    } else {
        tip_correction(rho) * root_correction(rho)
    }
}

/// Linear interpolation of grid values at radius `rho` (in R), clamped to the grid.
fn interp_grid(values: &[f64; N_R], rho: f64) -> f64 {
    let pos = (rho / DR).clamp(0.0, (N_R - 1) as f64);
    let j = (pos as usize).min(N_R - 2);
    let w = pos - j as f64;
    values[j] + w * (values[j + 1] - values[j])
}

/// The Ainslie model for one ambient turbulence intensity: precomputed induction shape and the
/// marching step. Cheap to share; holds no per-particle state.
#[derive(Debug, Clone)]
pub struct Ainslie {
    /// `F_tip F_root / (2∫₀¹ F_tip F_root ρ dρ)` at the grid nodes, so that `a_j = a_mean · shape_j`.
    shape: [f64; N_R],
    ti: f64,
    step_r: f64,
}

impl Ainslie {
    /// Model for ambient turbulence intensity `ti` and marching step `step_r` (in R, default 0.1).
    pub fn new(ti: f64, step_r: f64) -> Self {
        let n = SHAPE_INTEGRAL_POINTS;
        let d = 1.0 / (n - 1) as f64;
        let integrand = |i: usize| {
            let rho = i as f64 * d;
            induction_shape(rho) * rho
        };
        let interior: f64 = (1..n - 1).map(integrand).sum();
        let integral = d * (interior + 0.5 * (integrand(0) + integrand(n - 1)));
        let mut shape = [0.0; N_R];
        for (j, s) in shape.iter_mut().enumerate() {
            *s = induction_shape(node_r(j)) / (2.0 * integral);
        }
        Self { shape, ti, step_r }
    }

    /// The ambient turbulence intensity driving the eddy viscosity.
    pub fn ti(&self) -> f64 {
        self.ti
    }

    /// Radial induction `a_j` at the grid nodes for rotor-mean induction `a_mean`
    /// (docs/physics/dwm.md, "Radial induction").
    pub fn induction(&self, a_mean: f64) -> [f64; N_R] {
        self.shape.map(|s| a_mean * s)
    }

    /// The expanded near-wake profile at the rotor plane (docs/physics/dwm.md, "Expanded-wake
    /// boundary condition"), travel distance 0.
    pub fn boundary_profile(&self, a_mean: f64) -> Profile {
        let a = self
            .induction(a_mean)
            .map(|a| a.clamp(-INDUCTION_CLIP, INDUCTION_CLIP));
        let m = A_AVE_POINTS;
        let d = 1.0 / (m - 1) as f64;
        let f = |i: usize| {
            let rho = i as f64 * d;
            rho * interp_grid(&a, rho)
        };
        let interior: f64 = (1..m - 1).map(f).sum();
        let a_ave = 2.0 * d * (interior + 0.5 * (f(0) + f(m - 1)));
        let f_w = 1.0 - 0.45 * a_ave * a_ave;

        let mut r_star = [0.0; N_R];
        for j in 0..N_R - 1 {
            let (r0, r1) = (node_r(j), node_r(j + 1));
            let expansion = (1.0 - a[j]) / (1.0 - 2.0 * a[j]);
            r_star[j + 1] = (expansion * (r1 * r1 - r0 * r0) + r_star[j] * r_star[j]).sqrt();
        }
        r_star.iter_mut().for_each(|r| *r *= f_w);
        let u_star = a.map(|a| 1.0 - 2.0 * a);

        let mut profile = Profile::free_stream();
        let mut k = 0;
        for (j, u) in profile.u.iter_mut().enumerate() {
            let r = node_r(j);
            while k + 1 < N_R && r_star[k + 1] < r {
                k += 1;
            }
            if k + 1 < N_R {
                let w = (r - r_star[k]) / (r_star[k + 1] - r_star[k]);
                *u = u_star[k] + w * (u_star[k + 1] - u_star[k]);
            }
        }
        profile
    }

    /// The marching step, in R.
    pub fn step_r(&self) -> f64 {
        self.step_r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Madsen induction polynomial of docs/physics/turbine.md, "Induction" (the turbine module owns
    /// the production copy).
    fn a_of_ct(ct: f64) -> f64 {
        0.2460 * ct + 0.0586 * ct * ct + 0.0883 * ct * ct * ct
    }

    fn close(got: f64, want: f64, rel: f64) {
        assert!(
            ((got - want) / want).abs() <= rel,
            "got {got}, want {want} (±{rel})"
        );
    }

    #[test]
    fn induction_matches_the_reference_at_ct_0_814() {
        let model = Ainslie::new(0.05, 0.1);
        let a_mean = a_of_ct(0.814);
        close(a_mean, 0.2867, 5e-4);
        let a = model.induction(a_mean);
        for (rho, want) in [(0.3, 0.3283), (0.5, 0.3273), (0.9, 0.2545), (1.0, 0.0598)] {
            close(interp_grid(&a, rho), want, 5e-3);
        }
        close(interp_grid(&a, 0.3), 0.3283, 5e-4);
    }

    #[test]
    fn boundary_profile_matches_the_reference_at_ct_0_814() {
        let model = Ainslie::new(0.05, 0.1);
        let p = model.boundary_profile(a_of_ct(0.814));
        for (rho, want) in [
            (0.0, 1.0),
            (0.5, 0.3438),
            (1.0, 0.3750),
            (1.25, 0.6899),
            (1.5, 1.0),
        ] {
            close(p.sample(rho).u, want, 5e-3);
        }
        assert_eq!(p.v, [0.0; N_R]);
    }

    #[test]
    fn marched_profile_matches_the_reference_up_to_10d() {
        let model = Ainslie::new(0.05, 0.1);
        let mut p = model.boundary_profile(a_of_ct(0.814));
        for (x_d, want) in [(2.0, 0.4765), (5.0, 0.3955), (8.0, 0.4673), (10.0, 0.5405)] {
            model.march_to(&mut p, 2.0 * x_d);
            close(p.u[0], want, 5e-3);
            if x_d == 5.0 {
                for (rho, want) in [(0.5, 0.4433), (1.0, 0.7045), (1.5, 0.9694)] {
                    close(p.sample(rho).u, want, 5e-3);
                }
            }
        }
        assert!((p.s_r - 20.0).abs() < 1e-9);
    }

    #[test]
    fn marching_in_pieces_lands_on_each_target() {
        let model = Ainslie::new(0.05, 0.1);
        let mut p = model.boundary_profile(0.25);
        model.march_to(&mut p, 0.55);
        assert!((p.s_r - 0.55).abs() < 1e-12);
        model.march_to(&mut p, 0.3);
        assert!((p.s_r - 0.55).abs() < 1e-12, "marching never goes back");
        assert!(p.min_u() < 1.0);
    }
}
