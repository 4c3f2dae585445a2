//! One turbine's wake deficit at a point (docs/physics/dwm.md, "Wind at a point").
//!
//! For a query point `P = (x, y, z)` and a source turbine:
//! 1. its sensing chain (active particles from the boundary on, x strictly increasing) must bracket
//!    x, otherwise the contribution is zero (no wake upstream of the rotor or past the last particle);
//! 2. the wake centre `(y_c, z_c)` at x is interpolated through the particles, monotone cubic
//!    (PCHIP, Fritsch–Carlson derivatives; two particles each side) or linearly;
//! 3. each bracketing particle's profile is taken at its own travel distance, at
//!    `ρ = |(y − y_c, z − z_c)|/R`, giving `d = u_s (1 − U, V cos φ, V sin φ)`;
//! 4. emitted yawed particles rotate it: `d_x ← cos γ_e d_x − sin γ_e d_y`, `d_y ← sin γ_e d_x + d_y`;
//! 5. the two are blended linearly in x, `d = w d_k + (1 − w) d_{k+1}`,
//!    `w = (x_{k+1} − x)/(x_{k+1} − x_k)`.
//!
//! The farm subtracts the linear sum of all sources but the sensing turbine from the ambient wind.

use serde::{Deserialize, Serialize};

use super::added_turbulence;
use super::particles::{Particle, ParticleRing};

/// How the wake centre is interpolated between particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CentreInterpolation {
    /// Monotone piecewise cubic Hermite (PCHIP), the reference.
    #[default]
    Pchip,
    /// Piecewise linear.
    Linear,
}

/// A source wake cut at one streamwise position: bracketing particles, blend weight and centre.
#[derive(Debug, Clone, Copy)]
pub struct WakeSlice<'a> {
    near: &'a Particle,
    far: &'a Particle,
    /// Blend weight of the nearer (upstream) particle.
    weight: f64,
    centre_m: [f64; 2],
    radius_m: f64,
}

/// A source's contribution at a point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WakeContribution {
    /// Deficit vector `d` (subtracted from the ambient wind), m/s.
    pub deficit_ms: [f64; 3],
    /// Amplitude that multiplies the wake-added turbulence field, m/s (docs/physics/dwm.md,
    /// "Added turbulence").
    pub turbulence_scale_ms: [f64; 3],
}

impl<'a> WakeSlice<'a> {
    /// Cuts `ring`'s wake at `x_m`; `None` where the chain does not bracket x.
    pub fn at(
        ring: &'a ParticleRing,
        x_m: f64,
        radius_m: f64,
        interp: CentreInterpolation,
    ) -> Option<Self> {
        let xs = ring.chain_x();
        let n = xs.len();
        if n < 2 || !(x_m >= xs[0] && x_m <= xs[n - 1]) {
            return None;
        }
        let k = (xs.partition_point(|&xi| xi <= x_m).max(1) - 1).min(n - 2);
        let (near, far) = (ring.chain_particle(k), ring.chain_particle(k + 1));
        let weight = (xs[k + 1] - x_m) / (xs[k + 1] - xs[k]);
        let centre_m = match interp {
            CentreInterpolation::Linear => {
                [1, 2].map(|c| weight * near.pos_m[c] + (1.0 - weight) * far.pos_m[c])
            }
            CentreInterpolation::Pchip => [1, 2].map(|c| pchip(ring, k, x_m, c)),
        };
        Some(Self {
            near,
            far,
            weight,
            centre_m,
            radius_m,
        })
    }

    /// The interpolated wake centre `(y_c, z_c)`, m.
    pub fn centre_m(&self) -> [f64; 2] {
        self.centre_m
    }

    /// The contribution at lateral/vertical position `(y_m, z_m)`; the turbulence scale is only
    /// computed when `with_turbulence`.
    pub fn contribution(&self, y_m: f64, z_m: f64, with_turbulence: bool) -> WakeContribution {
        let dy = y_m - self.centre_m[0];
        let dz = z_m - self.centre_m[1];
        let dist = (dy * dy + dz * dz).sqrt();
        let (cos_phi, sin_phi) = if dist > 0.0 {
            (dy / dist, dz / dist)
        } else {
            (1.0, 0.0)
        };
        let rho_r = dist / self.radius_m;
        let mut out = WakeContribution::default();
        for (particle, w) in [(self.near, self.weight), (self.far, 1.0 - self.weight)] {
            if w == 0.0 {
                continue;
            }
            let s = particle.profile.sample(rho_r);
            let mut d_hat = [1.0 - s.u, s.v * cos_phi, s.v * sin_phi];
            let yaw = particle.yaw_emit_rad;
            if particle.emitted && yaw != 0.0 {
                let (sin_g, cos_g) = yaw.sin_cos();
                let [dx, dy, _] = d_hat;
                d_hat[0] = cos_g * dx - sin_g * dy;
                d_hat[1] = sin_g * dx + dy;
            }
            let scale = w * particle.u_scale_ms;
            let turbulence = with_turbulence.then(|| added_turbulence::amplitude(d_hat, s.du_drho));
            for c in 0..3 {
                out.deficit_ms[c] += scale * d_hat[c];
                if let Some(t) = turbulence {
                    out.turbulence_scale_ms[c] += scale * t[c];
                }
            }
        }
        out
    }
}

/// PCHIP value at `x` of coordinate `c` of the chain on interval `[k, k+1]`.
fn pchip(ring: &ParticleRing, k: usize, x: f64, c: usize) -> f64 {
    let xs = ring.chain_x();
    let n = xs.len();
    let y = |i: usize| ring.chain_particle(i).pos_m[c];
    let h = |i: usize| xs[i + 1] - xs[i];
    let secant = |i: usize| (y(i + 1) - y(i)) / h(i);
    // Derivative at chain node i from its neighbours (Fritsch–Carlson, scipy's end rule).
    let slope = |i: usize| -> f64 {
        if n == 2 {
            return secant(0);
        }
        if i == 0 || i == n - 1 {
            let (a, b) = if i == 0 { (0, 1) } else { (n - 2, n - 3) };
            let (h0, h1, d0, d1) = (h(a), h(b), secant(a), secant(b));
            let d = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
            return if d.signum() != d0.signum() || d0 == 0.0 {
                0.0
            } else if d0.signum() != d1.signum() && d.abs() > 3.0 * d0.abs() {
                3.0 * d0
            } else {
                d
            };
        }
        let (d0, d1) = (secant(i - 1), secant(i));
        if d0 * d1 <= 0.0 {
            return 0.0;
        }
        let (w1, w2) = (2.0 * h(i) + h(i - 1), h(i) + 2.0 * h(i - 1));
        (w1 + w2) / (w1 / d0 + w2 / d1)
    };
    let hk = h(k);
    let t = (x - xs[k]) / hk;
    let (t2, t3) = (t * t, t * t * t);
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + t;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    h00 * y(k) + h10 * hk * slope(k) + h01 * y(k + 1) + h11 * hk * slope(k + 1)
}

#[cfg(test)]
mod tests {
    use super::super::ainslie::Ainslie;
    use super::*;

    const R: f64 = 89.15;

    /// A ring whose emitted particles sit at x = 50, 100, … with centres y = f(x).
    fn ring_with(f: impl Fn(f64) -> f64, yaw_rad: f64) -> ParticleRing {
        let model = Ainslie::new(0.05, 0.1);
        let boundary = Particle {
            pos_m: [0.0, f(0.0), 119.0],
            vel_ms: [10.0, 0.0, 0.0],
            emitted: false,
            x_emit_m: 0.0,
            yaw_emit_rad: 0.0,
            u_scale_ms: 10.0,
            profile: model.boundary_profile(0.2867),
        };
        let mut ring = ParticleRing::new(6, boundary.clone());
        for _ in 0..5 {
            *ring.emit(0.0, yaw_rad) = boundary.clone();
            ring.emitted_mut().for_each(|p| {
                p.pos_m[0] += 50.0;
                p.pos_m[1] = f(p.pos_m[0]);
            });
        }
        ring.rebuild_chain();
        ring
    }

    #[test]
    fn no_wake_outside_the_chain() {
        let ring = ring_with(|_| 0.0, 0.0);
        assert!(WakeSlice::at(&ring, -1.0, R, CentreInterpolation::Pchip).is_none());
        assert!(WakeSlice::at(&ring, 251.0, R, CentreInterpolation::Pchip).is_none());
        assert!(WakeSlice::at(&ring, 250.0, R, CentreInterpolation::Pchip).is_some());
    }

    #[test]
    fn pchip_reproduces_a_straight_line_and_stays_monotone() {
        let ring = ring_with(|x| -0.1 * x, 0.0);
        for x in [0.0, 20.0, 75.0, 130.0, 249.0] {
            let slice = WakeSlice::at(&ring, x, R, CentreInterpolation::Pchip).unwrap();
            assert!((slice.centre_m()[0] + 0.1 * x).abs() < 1e-9);
        }
        let ring = ring_with(|x| if x < 120.0 { 0.0 } else { -30.0 }, 0.0);
        let mut last = f64::INFINITY;
        for i in 0..=250 {
            let y = WakeSlice::at(&ring, i as f64, R, CentreInterpolation::Pchip)
                .unwrap()
                .centre_m()[0];
            assert!(
                y <= last + 1e-9 && (-30.0 - 1e-9..=1e-9).contains(&y),
                "overshoot at x = {i}: {y}"
            );
            last = y;
        }
    }

    #[test]
    fn deficit_is_blended_and_zero_outside_three_radii() {
        let ring = ring_with(|_| 0.0, 0.0);
        let slice = WakeSlice::at(&ring, 25.0, R, CentreInterpolation::Linear).unwrap();
        let centre = slice.contribution(0.0, 119.0, false);
        let want = 10.0 * (1.0 - ring.chain_particle(0).profile.u[0]);
        assert!((centre.deficit_ms[0] - want).abs() < 1e-12);
        assert_eq!(
            slice.contribution(3.01 * R, 119.0, true),
            WakeContribution::default()
        );
    }

    #[test]
    fn yawed_wake_carries_a_negative_lateral_velocity() {
        let ring = ring_with(|_| 0.0, 20f64.to_radians());
        let slice = WakeSlice::at(&ring, 120.0, R, CentreInterpolation::Pchip).unwrap();
        // Half a radius off the centre, where the near-wake profile has its deepest deficit.
        let d = slice.contribution(0.0, 119.0 + 0.5 * R, false).deficit_ms;
        // Seen wind is ambient − d, so a positive d_y means the wake pushes the flow towards −y.
        assert!(d[1] > 0.0 && d[0] > 0.0);
        assert!((d[1] / d[0] - 20f64.to_radians().tan()).abs() < 0.05);
    }
}
