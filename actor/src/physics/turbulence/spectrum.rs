//! The sheared Mann (1994) spectral tensor and its amplitude matrix (docs/physics/mann-boxes.md,
//! "Spectral tensor").
//!
//! * von Kármán energy spectrum `E(k) = ae L^{5/3} (kL)⁴ / (1 + (kL)²)^{17/6}` (here `ae = 1`).
//! * Eddy lifetime `τ(s)`, `s = max(kL, 0.005)`, by the rational approximation of
//!   docs/physics/mann-boxes.md, "Spectral tensor", and `β = Γ τ(|k| L)`.
//! * Sheared wave vector `k30 = k3 + β k1`, `k0² = k1² + k2² + k30²`.
//! * `C1 = β k1² (k0² − 2k30² + β k1 k30) / (k² (k1² + k2²))`,
//!   `C2 = k2 k0² (k1² + k2²)^{−3/2} atan2(β k1 √(k1² + k2²), k0² − k30 k1 β)`,
//!   `ζ1 = C1 − (k2/k1) C2`, `ζ2 = (k2/k1) C1 + C2` (`ζ1 = −β`, `ζ2 = 0` at `k1 = 0`).
//! * With `e = √(E(k0) / (4π k0⁴))` and `q = k0²/k²` the amplitude matrix `A` has rows
//!   u `[e ζ1 k2, e (k30 − ζ1 k1), −e k2]`, v `[e (ζ2 k2 − k30), −e ζ2 k1, e k1]`,
//!   w `[e q k2, −e q k1, 0]`; `A = 0` at `k = 0`. The tensor is `Φ = A Aᵀ` ([`MannTensor::phi`]
//!   gives its components in closed form, for docs/physics/mann-boxes.md, "Low-wavenumber
//!   correction").

use std::f64::consts::PI;

/// A 3 × 3 real matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// The Mann tensor for given `L` and `Γ` at `ae = 1`.
#[derive(Debug, Clone, Copy)]
pub struct MannTensor {
    l_m: f64,
    gamma: f64,
    /// `√(L^{17/3} / 4π)`: the constant part of `e`.
    e_const: f64,
}

/// Shear-distorted quantities at one wave vector, shared by `A` and `Φ`.
struct Sheared {
    k1: f64,
    k2: f64,
    k30: f64,
    k0_sq: f64,
    k_sq: f64,
    zeta1: f64,
    zeta2: f64,
    /// `e² = E(k0) / (4π k0⁴)`.
    e_sq: f64,
}

impl MannTensor {
    /// The tensor with length scale `l_m` (m) and anisotropy `gamma`.
    pub fn new(l_m: f64, gamma: f64) -> Self {
        Self {
            l_m,
            gamma,
            e_const: (l_m.powf(17.0 / 3.0) / (4.0 * PI)).sqrt(),
        }
    }

    /// Energy spectrum `E(k)` at `ae = 1`, in m³/s² per (rad/m) for unit `ae`.
    pub fn energy(&self, k: f64) -> f64 {
        let kl = k * self.l_m;
        self.l_m.powf(5.0 / 3.0) * kl.powi(4) / (1.0 + kl * kl).powf(17.0 / 6.0)
    }

    /// Non-dimensional eddy lifetime `τ(s)` for `s = kL`, floored at `s = 0.005`.
    pub fn eddy_lifetime(s: f64) -> f64 {
        let s = s.max(0.005);
        let s2 = s * s;
        (1.0 + s2).sqrt().cbrt() / s * (1.2050983 - 0.0407977 * s + 1.1050803 * s2)
            / (1.0 - 0.0410389 * s + 1.1050902 * s2)
    }

    fn sheared(&self, k: [f64; 3]) -> Option<Sheared> {
        let [k1, k2, k3] = k;
        let k_sq = k1 * k1 + k2 * k2 + k3 * k3;
        if k_sq == 0.0 {
            return None;
        }
        let beta = self.gamma * Self::eddy_lifetime(k_sq.sqrt() * self.l_m);
        let k30 = k3 + beta * k1;
        let kh_sq = k1 * k1 + k2 * k2;
        let k0_sq = kh_sq + k30 * k30;
        let (zeta1, zeta2) = if k1 == 0.0 {
            (-beta, 0.0)
        } else {
            let c1 = beta * k1 * k1 * (k0_sq - 2.0 * k30 * k30 + beta * k1 * k30) / (k_sq * kh_sq);
            let kh = kh_sq.sqrt();
            let c2 = k2 * k0_sq / (kh_sq * kh) * (beta * k1 * kh).atan2(k0_sq - k30 * k1 * beta);
            let r = k2 / k1;
            (c1 - r * c2, r * c1 + c2)
        };
        // x^{−17/12} = 1 / (x · (x^{1/12})⁵), with x^{1/12} = ∛√√x (cheaper than powf).
        let x = 1.0 + k0_sq * self.l_m * self.l_m;
        let t = x.sqrt().sqrt().cbrt();
        let t2 = t * t;
        let e = self.e_const / (x * t2 * t2 * t);
        Some(Sheared {
            k1,
            k2,
            k30,
            k0_sq,
            k_sq,
            zeta1,
            zeta2,
            e_sq: e * e,
        })
    }

    /// Amplitude matrix `A(k)` at `ae = 1` without the volume factor (rows u, v, w; columns the
    /// three noise components).
    pub fn amplitude(&self, k: [f64; 3]) -> Mat3 {
        let Some(s) = self.sheared(k) else {
            return [[0.0; 3]; 3];
        };
        let e = s.e_sq.sqrt();
        let q = s.k0_sq / s.k_sq;
        [
            [e * s.zeta1 * s.k2, e * (s.k30 - s.zeta1 * s.k1), -e * s.k2],
            [e * (s.zeta2 * s.k2 - s.k30), -e * s.zeta2 * s.k1, e * s.k1],
            [e * q * s.k2, -e * q * s.k1, 0.0],
        ]
    }

    /// The spectral tensor `Φ_ij(k)` at `ae = 1` from its closed forms (as used by
    /// docs/physics/mann-boxes.md, "Low-wavenumber correction").
    pub fn phi(&self, k: [f64; 3]) -> Mat3 {
        let Some(s) = self.sheared(k) else {
            return [[0.0; 3]; 3];
        };
        let (k1, k2, k30, z1, z2) = (s.k1, s.k2, s.k30, s.zeta1, s.zeta2);
        let kh_sq = k1 * k1 + k2 * k2;
        let a = s.e_sq; // E/(4π k0⁴)
        let q = s.k0_sq / s.k_sq;
        let p11 = a * (s.k0_sq - k1 * k1 - 2.0 * k1 * k30 * z1 + kh_sq * z1 * z1);
        let p22 = a * (s.k0_sq - k2 * k2 - 2.0 * k2 * k30 * z2 + kh_sq * z2 * z2);
        let p33 = a * q * q * kh_sq;
        let p12 = a * (-k1 * k2 - k1 * k30 * z2 - k2 * k30 * z1 + kh_sq * z1 * z2);
        let p13 = a * q * (-k1 * k30 + kh_sq * z1);
        let p23 = a * q * (-k2 * k30 + kh_sq * z2);
        [[p11, p12, p13], [p12, p22, p23], [p13, p23, p33]]
    }

    /// `Φ11(k)` alone (the integrand of the one-point spectrum F11; docs/physics/mann-boxes.md,
    /// "Scaling to the target TI").
    pub fn phi11(&self, k: [f64; 3]) -> f64 {
        self.sheared(k).map_or(0.0, |s| {
            let kh_sq = s.k1 * s.k1 + s.k2 * s.k2;
            s.e_sq
                * (s.k0_sq - s.k1 * s.k1 - 2.0 * s.k1 * s.k30 * s.zeta1 + kh_sq * s.zeta1 * s.zeta1)
        })
    }

    /// Length scale `L` in metres.
    pub fn l_m(&self) -> f64 {
        self.l_m
    }
}

/// Signed wavenumber index of FFT-order index `m` on an axis of `n` points:
/// `0 … ⌈n/2⌉−1` then `−⌊n/2⌋ … −1` (for even `n`: `0 … n/2−1, −n/2 … −1`;
/// docs/physics/mann-boxes.md, "Generation", step 1).
#[inline]
pub fn signed_index(m: usize, n: usize) -> i64 {
    if m < n.div_ceil(2) {
        m as i64
    } else {
        m as i64 - n as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a_at(t: &MannTensor, k: [f64; 3]) -> Mat3 {
        let a = t.amplitude(k);
        let mut p = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                p[i][j] = (0..3).map(|m| a[i][m] * a[j][m]).sum();
            }
        }
        p
    }

    #[test]
    fn amplitude_squared_is_the_tensor() {
        let t = MannTensor::new(33.6, 3.9);
        for k in [
            [0.01, 0.02, -0.03],
            [-0.2, 0.001, 0.05],
            [0.0, 0.03, 0.01],
            [1e-4, -2e-3, 3e-3],
        ] {
            let (aat, phi) = (a_at(&t, k), t.phi(k));
            for i in 0..3 {
                for j in 0..3 {
                    let scale = phi[0][0].abs() + phi[1][1].abs() + phi[2][2].abs();
                    assert!(
                        (aat[i][j] - phi[i][j]).abs() < 1e-9 * scale,
                        "k {k:?} ({i},{j}): {} vs {}",
                        aat[i][j],
                        phi[i][j]
                    );
                }
            }
            assert!((t.phi11(k) - phi[0][0]).abs() <= 1e-12 * phi[0][0].abs());
        }
    }

    #[test]
    fn zero_shear_gives_the_isotropic_tensor() {
        let t = MannTensor::new(33.6, 0.0);
        for k in [[0.01, 0.02, -0.03], [-0.2, 0.001, 0.05], [0.0, 0.03, 0.01]] {
            let k_sq: f64 = k.iter().map(|x| x * x).sum();
            let f = t.energy(k_sq.sqrt()) / (4.0 * PI * k_sq * k_sq);
            let phi = t.phi(k);
            for i in 0..3 {
                for j in 0..3 {
                    let iso = f * (if i == j { k_sq } else { 0.0 } - k[i] * k[j]);
                    assert!(
                        (phi[i][j] - iso).abs() < 1e-9 * f * k_sq,
                        "({i},{j}) {} vs {iso}",
                        phi[i][j]
                    );
                }
            }
        }
    }

    #[test]
    fn amplitude_vanishes_at_the_origin() {
        assert_eq!(
            MannTensor::new(33.6, 3.9).amplitude([0.0; 3]),
            [[0.0; 3]; 3]
        );
    }
}
