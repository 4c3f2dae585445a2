//! Seed-free expectations of a box's statistics (docs/physics/mann-boxes.md,
//! "Seed-free expectations").
//!
//! With `C_i = (1/√2) Σ_j A_ij n_j` and `E|n_j|² = 2`, each mode carries `E|C_i|² = Σ_j A_ij²`.
//! The variance of component i is the sum over the full spectrum: modes with `0 < m1 < N1/2`
//! count twice (their conjugates fill the other half axis); on the planes `m1 = 0, N1/2` each
//! conjugate pair counts twice its canonical member and a self-conjugate (real) point half.
//! The box's u spectrum along x, as a two-sided density comparable with `F11(k1)`, is
//! `S_u(k1) = Σ_{m2, m3} Σ_j A_1j² / Δk1`. Neither needs an FFT or noise.

use rayon::prelude::*;

use super::amplitudes::BoxAmplitudes;
use super::params::BoxSpec;

/// Expected variance of u', v', w' (m²/s²) of boxes of `spec` generated at `ae`.
pub fn expected_variance(spec: &BoxSpec, ae: f64) -> [f64; 3] {
    let amps = BoxAmplitudes::new(spec, ae);
    let [n1, n2, n3] = spec.n;
    let per_plane: Vec<[f64; 3]> = (0..=n1 / 2)
        .into_par_iter()
        .map(|m1| {
            let edge = m1 == 0 || m1 == n1 / 2;
            let mut slab = Vec::new();
            amps.slab(m1, &mut slab);
            let mut sum = [0.0; 3];
            for m2 in 0..n2 {
                for m3 in 0..n3 {
                    let weight = if !edge {
                        2.0
                    } else {
                        let (a, b) = (m2 * n3 + m3, ((n2 - m2) % n2) * n3 + (n3 - m3) % n3);
                        match a.cmp(&b) {
                            std::cmp::Ordering::Less => 2.0,
                            std::cmp::Ordering::Equal => 0.5,
                            std::cmp::Ordering::Greater => 0.0,
                        }
                    };
                    if weight > 0.0 {
                        for (s, row) in sum.iter_mut().zip(&slab[m2 * n3 + m3]) {
                            *s += weight * row.iter().map(|x| x * x).sum::<f64>();
                        }
                    }
                }
            }
            sum
        })
        .collect();
    per_plane.iter().fold([0.0; 3], |acc, p| {
        [acc[0] + p[0], acc[1] + p[1], acc[2] + p[2]]
    })
}

/// Expected standard deviation of u', v', w' (m/s) at `ae`.
pub fn expected_std(spec: &BoxSpec, ae: f64) -> [f64; 3] {
    expected_variance(spec, ae).map(f64::sqrt)
}

/// The box's expected u spectrum `S_u(k1)` at half-axis index `m1` (`0 < m1 < N1/2`), at `ae`,
/// in m³/s² per rad/m, comparable with `F11(k1)`.
pub fn expected_u_spectrum(amps: &BoxAmplitudes, n: [usize; 3], m1: usize) -> f64 {
    debug_assert!(
        m1 > 0 && m1 < n[0] / 2,
        "m1 = {m1} is not an interior half-axis index"
    );
    let mut slab = Vec::new();
    amps.slab(m1, &mut slab);
    slab.iter()
        .map(|a| a[0].iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        / amps.dk()[0]
}
