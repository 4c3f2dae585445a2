//! Low-wavenumber correction of the amplitude matrix (Mann 1998, eq. 47;
//! docs/physics/mann-boxes.md, "Low-wavenumber correction").
//!
//! A box resolves only wave vectors on its grid, so the few modes nearest the origin stand for a
//! whole cell of the spectrum where `Φ` changes fast. For `|k1| < 3/L`, `|k2| < 4π/L2` and
//! `|k3| < 4π/L3` the amplitude is replaced by the symmetric square root of
//!
//! `Φ̄(k) = 1.22686 · (2π/L1) · ∬ Φ(k1, k2 + κ2, k3 + κ3) sinc²(κ2 L2/2) sinc²(κ3 L3/2) dκ2 dκ3`,
//!
//! integrated by the trapezoidal rule on a local grid spanning `κ2 ∈ ±2π/L2`, `κ3 ∈ ±2π/L3`
//! (`sinc x = sin x / x`). The factor `1.22686 = (π / ∫_{−π}^{π} sinc² x dx)²` restores the sinc²
//! mass cut off outside one cell on either side. `Φ̄` already carries the volume `Δk1 Δk2 Δk3`, so
//! the square root replaces `A · √(Δk1 Δk2 Δk3)`. The local grid has `N2 × N3` points as in the
//! reference, capped at [`MAX_LOCAL_POINTS`] per axis (the integrand vanishes smoothly at the
//! edges; halving the capped grid changes the result by less than 1e-3, see the tests).

use nalgebra::{Matrix3, SymmetricEigen};
use rayon::prelude::*;
use std::f64::consts::PI;

use super::spectrum::{signed_index, MannTensor, Mat3};

/// Ratio restoring the sinc² mass outside `±π` in two dimensions.
const SINC_MASS_FACTOR: f64 = 1.22686;
/// Most points per axis of the local integration grid.
pub const MAX_LOCAL_POINTS: usize = 64;
/// Fewest points per axis of the local integration grid (for very narrow boxes).
const MIN_LOCAL_POINTS: usize = 16;

/// Whether the correction applies at `k` for a box of lengths `lengths_m`.
pub fn applies(k: [f64; 3], l_m: f64, lengths_m: [f64; 3]) -> bool {
    k[0].abs() < 3.0 / l_m
        && k[1].abs() < 4.0 * PI / lengths_m[1]
        && k[2].abs() < 4.0 * PI / lengths_m[2]
}

/// Corrected amplitude at `k` including the volume factor: `√Φ̄(k)` by eigen-decomposition,
/// negative round-off eigenvalues clipped to zero. `local_points` are the reference's `(N2, N3)`.
pub fn corrected_amplitude(
    tensor: &MannTensor,
    k: [f64; 3],
    lengths_m: [f64; 3],
    local_points: [usize; 2],
) -> Mat3 {
    let [n2, n3] = local_points.map(|n| n.clamp(MIN_LOCAL_POINTS, MAX_LOCAL_POINTS));
    let (h2, h3) = (2.0 * PI / lengths_m[1], 2.0 * PI / lengths_m[2]);
    let nodes = |n: usize, h: f64, length: f64| -> Vec<(f64, f64)> {
        let d = 2.0 * h / (n - 1) as f64;
        (0..n)
            .map(|i| {
                let kappa = -h + i as f64 * d;
                let edge = if i == 0 || i == n - 1 { 0.5 } else { 1.0 };
                (kappa, edge * d * sinc_sq(kappa * length / 2.0))
            })
            .collect()
    };
    let (g2, g3) = (nodes(n2, h2, lengths_m[1]), nodes(n3, h3, lengths_m[2]));
    let mut sum = [[0.0f64; 3]; 3];
    for &(kappa2, w2) in &g2 {
        for &(kappa3, w3) in &g3 {
            let w = w2 * w3;
            if w == 0.0 {
                continue;
            }
            let phi = tensor.phi([k[0], k[1] + kappa2, k[2] + kappa3]);
            for (s, p) in sum.iter_mut().flatten().zip(phi.iter().flatten()) {
                *s += w * p;
            }
        }
    }
    let factor = SINC_MASS_FACTOR * 2.0 * PI / lengths_m[0];
    symmetric_sqrt(&sum.map(|row| row.map(|x| x * factor)))
}

/// Symmetric square root of a symmetric positive semi-definite matrix.
pub fn symmetric_sqrt(m: &Mat3) -> Mat3 {
    let eig = SymmetricEigen::new(Matrix3::from_fn(|i, j| m[i][j]));
    let root = eig.eigenvalues.map(|l| l.max(0.0).sqrt());
    let s = eig.eigenvectors * Matrix3::from_diagonal(&root) * eig.eigenvectors.transpose();
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| s[(i, j)]))
}

fn sinc_sq(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0
    } else {
        let s = x.sin() / x;
        s * s
    }
}

/// The corrected amplitudes of one box, looked up by grid index `(m1, m2, m3)` (FFT order).
#[derive(Debug, Default)]
pub struct CorrectionTable {
    /// For each `m1` below the cut, the corrected `(m2, m3, A)` entries.
    by_m1: Vec<Vec<(usize, usize, Mat3)>>,
}

impl CorrectionTable {
    /// Computes the corrected amplitudes (volume factor included, `ae = 1`) of every mode of an
    /// `n` grid of lengths `lengths_m` where the correction applies, in parallel.
    pub fn new(tensor: &MannTensor, n: [usize; 3], lengths_m: [f64; 3]) -> Self {
        let dk = [0, 1, 2].map(|i| 2.0 * PI / lengths_m[i]);
        let near = |n: usize| -> Vec<(usize, f64)> {
            let mut v = vec![0, 1 % n, n - 1];
            v.sort_unstable();
            v.dedup();
            v.into_iter()
                .map(|m| (m, signed_index(m, n) as f64))
                .collect()
        };
        let (near2, near3) = (near(n[1]), near(n[2]));
        let m1_cut = (0..=n[0] / 2)
            .take_while(|&m1| (m1 as f64 * dk[0]) < 3.0 / tensor.l_m())
            .count();
        let mut jobs: Vec<(usize, usize, usize, [f64; 3])> = Vec::new();
        for m1 in 0..m1_cut {
            for &(m2, s2) in &near2 {
                for &(m3, s3) in &near3 {
                    let k = [m1 as f64 * dk[0], s2 * dk[1], s3 * dk[2]];
                    if (m1, m2, m3) != (0, 0, 0) && applies(k, tensor.l_m(), lengths_m) {
                        jobs.push((m1, m2, m3, k));
                    }
                }
            }
        }
        let amps: Vec<Mat3> = jobs
            .par_iter()
            .map(|&(_, _, _, k)| corrected_amplitude(tensor, k, lengths_m, [n[1], n[2]]))
            .collect();
        let mut by_m1 = vec![Vec::new(); m1_cut];
        for (&(m1, m2, m3, _), a) in jobs.iter().zip(amps) {
            by_m1[m1].push((m2, m3, a));
        }
        Self { by_m1 }
    }

    /// The corrected amplitude at grid index `(m1, m2, m3)`, if the correction applies there.
    #[inline]
    pub fn get(&self, m1: usize, m2: usize, m3: usize) -> Option<&Mat3> {
        self.by_m1
            .get(m1)?
            .iter()
            .find(|e| e.0 == m2 && e.1 == m3)
            .map(|e| &e.2)
    }

    /// The corrected `(m2, m3, A)` entries of slab `m1`.
    pub fn entries(&self, m1: usize) -> impl Iterator<Item = (usize, usize, &Mat3)> {
        self.by_m1
            .get(m1)
            .into_iter()
            .flatten()
            .map(|e| (e.0, e.1, &e.2))
    }

    /// Number of corrected modes.
    pub fn len(&self) -> usize {
        self.by_m1.iter().map(Vec::len).sum()
    }

    /// Whether no mode is corrected.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_root_squares_back() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let r = symmetric_sqrt(&m);
        for i in 0..3 {
            for j in 0..3 {
                let sq: f64 = (0..3).map(|l| r[i][l] * r[l][j]).sum();
                assert!((sq - m[i][j]).abs() < 1e-12, "({i},{j})");
            }
        }
    }

    #[test]
    fn capped_local_grid_is_converged() {
        // Reference box (4096, 512, 64): halving the capped local grid changes the corrected
        // amplitude by less than 1e-3, so the trapezoidal error (∝ spacing²) of the capped grid,
        // and its distance to the uncapped 512 × 64 grid, is about a quarter of that or less.
        let t = MannTensor::new(33.6, 3.9);
        let lengths = [4096.0 * 8.915, 512.0 * 17.83, 64.0 * 17.83];
        let k = [2.0 * PI / lengths[0] * 3.0, 2.0 * PI / lengths[1], 0.0];
        let capped = corrected_amplitude(&t, k, lengths, [512, 64]);
        let half = corrected_amplitude(&t, k, lengths, [32, 32]);
        let norm: f64 = capped.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
        let diff: f64 = capped
            .iter()
            .flatten()
            .zip(half.iter().flatten())
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            norm > 0.0 && diff < 1e-3 * norm,
            "relative change {}",
            diff / norm
        );
    }
}
