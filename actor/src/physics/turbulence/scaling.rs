//! Scaling a box to the target turbulence intensity (docs/physics/mann-boxes.md,
//! "Scaling to the target TI").
//!
//! Spectral method (default): the one-point spectrum `F11(k1) = ∬ Φ11(k1, k2, k3) dk2 dk3` is
//! integrated by the trapezoidal rule on the symmetric log grid `±10^{−6…2}` rad/m with
//! [`POINTS_PER_SIDE`] points per side (Φ11 is even in k2, so only k2 > 0 is evaluated, with
//! doubled weights). The resolvable variance is `σ_u² = Σ_{k1 = 2π/Lx…π/Δx} 2 F11(k1) Δk1`,
//! `Δk1 = 2π/Lx`. For long boxes F11 is evaluated directly at the [`EXACT_LOWEST`] lowest k1,
//! and above them at [`NODES_PER_DECADE`] log-spaced k1 with a Catmull-Rom cubic in
//! `(ln k1, ln F11)` between them (relative error below 1e-5, see the tests). With
//! `ae = 1` this gives `ae_new = (TI·U)² / σ_u²(ae = 1)` and the box is generated at `ae_new`;
//! the recorded scale is `s = √(ae_new / ae_initial)`.
//!
//! Sample-std method (option): `s = TI·U / std(u')`, applied to all three components, and
//! `ae_new = ae_initial · s²`.

use rayon::prelude::*;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::{Mutex, OnceLock};

use super::params::BoxSpec;
use super::spectrum::MannTensor;

/// Grid points per side of the log grid of the F11 integral.
pub const POINTS_PER_SIDE: usize = 400;
/// k1 nodes per decade where F11 is evaluated for long boxes.
pub const NODES_PER_DECADE: f64 = 16.0;
/// The lowest k1 of the axis, which carry most of the variance, are always evaluated directly.
pub const EXACT_LOWEST: usize = 16;

/// Trapezoidal nodes and weights of the symmetric log grid `±10^{−6…2}`, positive side only;
/// the weights are those of the full symmetric grid.
fn log_grid() -> Vec<(f64, f64)> {
    let k: Vec<f64> = (0..POINTS_PER_SIDE)
        .map(|i| 10f64.powf(-6.0 + 8.0 * i as f64 / (POINTS_PER_SIDE - 1) as f64))
        .collect();
    (0..k.len())
        .map(|i| {
            let left = if i == 0 { -k[0] } else { k[i - 1] };
            let right = if i + 1 == k.len() { k[i] } else { k[i + 1] };
            (k[i], (right - left) / 2.0)
        })
        .collect()
}

/// One-point u spectrum `F11(k1)` at `ae = 1`, in m³/s² per rad/m (two-sided in k1).
pub fn f11(tensor: &MannTensor, k1: f64) -> f64 {
    let grid = log_grid();
    let mut total = 0.0;
    for &(k2, w2) in &grid {
        let mut row = 0.0;
        for &(k3, w3) in &grid {
            row += w3 * (tensor.phi11([k1, k2, k3]) + tensor.phi11([k1, k2, -k3]));
        }
        total += 2.0 * w2 * row;
    }
    total
}

/// `F11` at every k1 of the box's half axis `m1 = 1…N1/2` (`ae = 1`), evaluated exactly for short
/// boxes and by log-log interpolation between log-spaced nodes for long ones.
pub fn f11_on_axis(tensor: &MannTensor, n1: usize, dx_m: f64) -> Vec<f64> {
    let dk1 = 2.0 * PI / (n1 as f64 * dx_m);
    let k1: Vec<f64> = (1..=n1 / 2).map(|m| m as f64 * dk1).collect();
    let exact = EXACT_LOWEST.min(k1.len());
    let (lo, hi) = (k1[exact.min(k1.len() - 1)].ln(), k1[k1.len() - 1].ln());
    let nodes = (((hi - lo) / 10f64.ln() * NODES_PER_DECADE).ceil() as usize + 1).max(3);
    if exact + nodes >= k1.len() {
        return k1.par_iter().map(|&k| f11(tensor, k)).collect();
    }
    let ln_k: Vec<f64> = (0..nodes)
        .map(|i| lo + (hi - lo) * i as f64 / (nodes - 1) as f64)
        .collect();
    let ln_f: Vec<f64> = ln_k
        .par_iter()
        .map(|&l| f11(tensor, l.exp()).ln())
        .collect();
    let step = (hi - lo) / (nodes - 1) as f64;
    // Catmull-Rom cubic through the nodes; ghost nodes beyond the ends continue the parabola
    // through the last three nodes.
    let node = |i: isize| -> f64 {
        let l = nodes - 1;
        match i {
            i if i < 0 => 3.0 * ln_f[0] - 3.0 * ln_f[1] + ln_f[2],
            i if i as usize > l => 3.0 * ln_f[l] - 3.0 * ln_f[l - 1] + ln_f[l - 2],
            i => ln_f[i as usize],
        }
    };
    let mut out: Vec<f64> = k1[..exact].par_iter().map(|&k| f11(tensor, k)).collect();
    out.extend(k1[exact..].iter().map(|k| {
        let t = ((k.ln() - lo) / step).max(0.0);
        let i = (t.floor() as usize).min(nodes - 2) as isize;
        let f = t - i as f64;
        let (p0, p1, p2, p3) = (node(i - 1), node(i), node(i + 1), node(i + 2));
        let cubic = p1
            + 0.5
                * f
                * (p2 - p0
                    + f * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + f * (3.0 * (p1 - p2) + p3 - p0)));
        cubic.exp()
    }));
    out
}

/// Theoretical `σ_u²` of the box's resolvable k1 band at `ae = 1`. It depends only on
/// `(L, Γ, N1, Δx)`; results are remembered for the process, so a library of boxes with equal
/// parameters integrates F11 once.
pub fn spectral_variance_unit_ae(spec: &BoxSpec) -> f64 {
    static MEMO: OnceLock<Mutex<HashMap<[u64; 4], f64>>> = OnceLock::new();
    let key = [
        spec.mann.l_m.to_bits(),
        spec.mann.gamma.to_bits(),
        spec.n[0] as u64,
        spec.dx_m[0].to_bits(),
    ];
    let memo = MEMO.get_or_init(Default::default);
    if let Some(&v) = memo.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return v;
    }
    let v = integrate_band(spec);
    memo.lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(key, v);
    v
}

fn integrate_band(spec: &BoxSpec) -> f64 {
    let tensor = MannTensor::new(spec.mann.l_m, spec.mann.gamma);
    let dk1 = 2.0 * PI / (spec.n[0] as f64 * spec.dx_m[0]);
    f11_on_axis(&tensor, spec.n[0], spec.dx_m[0])
        .iter()
        .map(|f| 2.0 * f * dk1)
        .sum()
}

/// `ae_new` of the spectral method: the `ae` at which the resolvable σ_u equals `TI·U`.
pub fn spectral_ae(spec: &BoxSpec) -> f64 {
    spec.target_sigma_ms().powi(2) / spectral_variance_unit_ae(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolated_f11_matches_direct_evaluation() {
        let t = MannTensor::new(33.6, 3.9);
        let (n1, dx) = (4096, 8.915);
        let on_axis = f11_on_axis(&t, n1, dx);
        let dk1 = 2.0 * PI / (n1 as f64 * dx);
        for m in [2usize, 5, 17, 19, 57, 400, 1333, 2047] {
            let direct = f11(&t, m as f64 * dk1);
            let rel = (on_axis[m - 1] / direct - 1.0).abs();
            assert!(rel < 1e-5, "m1 = {m}: relative error {rel}");
        }
    }

    #[test]
    fn f11_has_the_inertial_range_slope() {
        // d ln F11 / d ln k1 → −5/3 above k1 ≈ 1/L (the von Kármán spectrum of
        // docs/physics/mann-boxes.md, "Spectral tensor").
        let t = MannTensor::new(33.6, 3.9);
        let l = 33.6;
        for (a, b) in [
            (5.0 / l, 10.0 / l),
            (10.0 / l, 30.0 / l),
            (30.0 / l, 100.0 / l),
        ] {
            let slope = (f11(&t, b) / f11(&t, a)).ln() / (b / a).ln();
            assert!(
                (slope + 5.0 / 3.0).abs() < 0.05,
                "slope {slope} on [{a}, {b}]"
            );
        }
    }
}
