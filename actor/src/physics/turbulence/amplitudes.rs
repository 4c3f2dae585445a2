//! The amplitude matrices of all modes of a box grid (docs/physics/mann-boxes.md, "Generation"
//! steps 1–2 and "Low-wavenumber correction").
//!
//! Mode `(m1, m2, m3)` has `k = (2π m1/L1, 2π m2/L2, 2π m3/L3)` (m2, m3 signed in FFT order) and
//! amplitude `A(k) √(8π³/(L1 L2 L3)) √ae`, or the corrected `√Φ̄(k) √ae` of
//! [`super::low_wavenumber`] where that applies. Mirroring k2 leaves `β`, `k30` and `ζ1` unchanged
//! and flips the sign of `ζ2`, so `A(k1, −k2, k3) = diag(1, −1, 1) A(k) diag(−1, 1, −1)`: a slab
//! of constant `m1` evaluates the tensor only for `k2 ≥ 0`.

use std::f64::consts::PI;

use super::low_wavenumber::CorrectionTable;
use super::params::BoxSpec;
use super::spectrum::{signed_index, MannTensor, Mat3};

/// The amplitudes `A(k) √(8π³/(L1 L2 L3)) √ae` of every mode of a box, with the low-wavenumber
/// correction where the spec enables it (shared by the generator and [`super::expectation`]).
pub struct BoxAmplitudes {
    tensor: MannTensor,
    table: CorrectionTable,
    n: [usize; 3],
    dk: [f64; 3],
    sqrt_ae: f64,
    amp_factor: f64,
}

impl BoxAmplitudes {
    /// Amplitudes of the box of `spec` at `ae` (computes the correction table, in parallel).
    pub fn new(spec: &BoxSpec, ae: f64) -> Self {
        let tensor = MannTensor::new(spec.mann.l_m, spec.mann.gamma);
        let lengths = spec.lengths_m();
        let table = if spec.low_wavenumber_correction {
            CorrectionTable::new(&tensor, spec.n, lengths)
        } else {
            CorrectionTable::default()
        };
        let sqrt_ae = ae.sqrt();
        let amp_factor =
            (8.0 * PI.powi(3) / (lengths[0] * lengths[1] * lengths[2])).sqrt() * sqrt_ae;
        Self {
            tensor,
            table,
            n: spec.n,
            dk: lengths.map(|l| 2.0 * PI / l),
            sqrt_ae,
            amp_factor,
        }
    }

    /// The amplitude matrix at grid index `(m1, m2, m3)` (`m1` on the half axis, others in FFT
    /// order).
    #[inline]
    pub fn at(&self, m1: usize, m2: usize, m3: usize) -> Mat3 {
        match self.table.get(m1, m2, m3) {
            Some(corrected) => corrected.map(|row| row.map(|x| x * self.sqrt_ae)),
            None => {
                let k = [
                    m1 as f64 * self.dk[0],
                    signed_index(m2, self.n[1]) as f64 * self.dk[1],
                    signed_index(m3, self.n[2]) as f64 * self.dk[2],
                ];
                self.tensor
                    .amplitude(k)
                    .map(|row| row.map(|x| x * self.amp_factor))
            }
        }
    }

    /// All amplitudes of slab `m1`, index `m2 N3 + m3`, into `out` (resized to `N2 N3`).
    pub fn slab(&self, m1: usize, out: &mut Vec<Mat3>) {
        let [_, n2, n3] = self.n;
        out.clear();
        out.resize(n2 * n3, [[0.0; 3]; 3]);
        let k1 = m1 as f64 * self.dk[0];
        for m2 in 0..n2 {
            let s2 = signed_index(m2, n2);
            let mirror = (n2 - m2) % n2;
            // Evaluate k2 ≥ 0 (and a lone most negative k2 without a positive partner).
            if s2 < 0 && signed_index(mirror, n2) == -s2 {
                continue;
            }
            for m3 in 0..n3 {
                let k = [
                    k1,
                    s2 as f64 * self.dk[1],
                    signed_index(m3, n3) as f64 * self.dk[2],
                ];
                let a = self
                    .tensor
                    .amplitude(k)
                    .map(|row| row.map(|x| x * self.amp_factor));
                if mirror != m2 && s2 > 0 {
                    let col = [-1.0, 1.0, -1.0];
                    let rows = [1.0, -1.0, 1.0];
                    out[mirror * n3 + m3] =
                        [0, 1, 2].map(|i| [0, 1, 2].map(|j| rows[i] * a[i][j] * col[j]));
                }
                out[m2 * n3 + m3] = a;
            }
        }
        for (m2, m3, corrected) in self.table.entries(m1) {
            out[m2 * n3 + m3] = corrected.map(|row| row.map(|x| x * self.sqrt_ae));
        }
    }

    /// Wavenumber spacing `2π/Li` in rad/m.
    pub fn dk(&self) -> [f64; 3] {
        self.dk
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirrored_slab_equals_direct_evaluation() {
        for n in [[64, 8, 4], [64, 7, 5]] {
            let spec = BoxSpec {
                n,
                ..BoxSpec::default()
            };
            let amps = BoxAmplitudes::new(&spec, 0.5);
            let mut slab = Vec::new();
            for m1 in [0, 3, 20, 32] {
                amps.slab(m1, &mut slab);
                for m2 in 0..n[1] {
                    for m3 in 0..n[2] {
                        let (a, b) = (slab[m2 * n[2] + m3], amps.at(m1, m2, m3));
                        for (x, y) in a.iter().flatten().zip(b.iter().flatten()) {
                            assert!(
                                (x - y).abs() <= 1e-12 * (1.0 + y.abs()),
                                "n {n:?} mode ({m1},{m2},{m3})"
                            );
                        }
                    }
                }
            }
        }
    }
}
