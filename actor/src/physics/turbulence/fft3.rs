//! In-place inverse real 3-D FFT of a half spectrum (docs/physics/mann-boxes.md,
//! "Generation" step 5).
//!
//! Input: `C(m1, m2, m3)` for `m1 = 0…N1/2` (the real-FFT half axis, slowest), `m2` and `m3` in
//! FFT order (`m3` fastest), Hermitian on the planes `m1 = 0` and `m1 = N1/2`. Output:
//! `u(x, y, z) = Σ_m C(m) exp(+i k·x)` on the `N1 × N2 × N3` grid, z fastest, in the same
//! allocation (no 1/N normalisation, so no factor `N1 N2 N3` is needed afterwards).
//!
//! 1. Complex inverse FFT along z (contiguous rows), then along y inside each `m1` slab.
//! 2. Along x, the real transform of length `N1 = 2M` by one complex FFT of length `M`: with
//!    `X` the column's half spectrum, `Z[k] = (X[k] + X̄[M−k]) + i (X[k] − X̄[M−k]) e^{+2πik/N1}`
//!    for `k = 0…M−1`, and `z = IFFT_M(Z)` gives `z[n] = x[2n] + i x[2n+1]`.
//! 3. `z[n]` lands in slab `n`, so each pair of output planes `(2n, 2n+1)` is interleaved inside
//!    slab `n`; one pass per slab separates them, and the buffer is reinterpreted as `f32`.
//!
//! All 1-D transforms use `rustfft` plans made once per axis; rayon spreads slabs and column
//! blocks over threads. Each element is processed identically whatever the thread count, so the
//! result is bit-for-bit reproducible.

use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Columns (y-z points) handled together in the x transform.
const X_BLOCK: usize = 32;

/// Transforms the half spectrum `spec` (length `(N1/2+1)·N2·N3`) into the real field
/// (length `N1·N2·N3`, z fastest), reusing its allocation.
pub fn inverse_real_3d(mut spec: Vec<Complex<f32>>, n: [usize; 3]) -> Vec<f32> {
    let [n1, n2, n3] = n;
    let (m, p) = (n1 / 2, n2 * n3);
    assert!(
        n1.is_multiple_of(2) && spec.len() == (m + 1) * p,
        "half spectrum of {} values does not fit n = {n:?}",
        spec.len()
    );
    let mut planner = FftPlanner::<f32>::new();
    let (fz, fy, fx) = (
        planner.plan_fft_inverse(n3),
        planner.plan_fft_inverse(n2),
        planner.plan_fft_inverse(m),
    );

    // z: every row of N3 is contiguous.
    let rows_per_job = (1 << 16) / n3.max(1) + 1;
    spec.par_chunks_mut(rows_per_job * n3).for_each_init(
        || vec![Complex::default(); fz.get_inplace_scratch_len()],
        |scratch, rows| fz.process_with_scratch(rows, scratch),
    );
    // y: transpose each slab to make y contiguous, transform, transpose back.
    spec.par_chunks_mut(p).for_each_init(
        || {
            (
                vec![Complex::default(); p],
                vec![Complex::default(); fy.get_inplace_scratch_len()],
            )
        },
        |(t, scratch), slab| {
            transpose(slab, t, n2, n3);
            fy.process_with_scratch(t, scratch);
            transpose(t, slab, n3, n2);
        },
    );
    x_real_transform(&mut spec, &fx, n1, p);

    // Reinterpret as f32: slab n now holds (x[2n, j], x[2n+1, j]) pairs.
    let mut real = complex_to_floats(spec);
    real.par_chunks_mut(2 * p).take(m).for_each_init(
        || vec![0f32; 2 * p],
        |t, pair| {
            t.copy_from_slice(pair);
            for j in 0..p {
                pair[j] = t[2 * j];
                pair[p + j] = t[2 * j + 1];
            }
        },
    );
    real.truncate(n1 * p);
    real.shrink_to_fit();
    real
}

/// Step 2: the real transform along x, by blocks of columns, each block gathered from all slabs.
fn x_real_transform(spec: &mut [Complex<f32>], fx: &Arc<dyn Fft<f32>>, n1: usize, p: usize) {
    let m = n1 / 2;
    let twiddle: Vec<Complex<f32>> = (0..m)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n1 as f64;
            Complex::new(a.cos() as f32, a.sin() as f32)
        })
        .collect();
    let blocks = p.div_ceil(X_BLOCK);
    let mut pieces: Vec<Vec<&mut [Complex<f32>]>> =
        (0..blocks).map(|_| Vec::with_capacity(m + 1)).collect();
    for slab in spec.chunks_mut(p) {
        for (b, piece) in slab.chunks_mut(X_BLOCK).enumerate() {
            pieces[b].push(piece);
        }
    }
    pieces.into_par_iter().for_each_init(
        || {
            let zero = Complex::default();
            (
                vec![zero; X_BLOCK * (m + 1)],
                vec![zero; X_BLOCK * m],
                vec![zero; fx.get_inplace_scratch_len()],
            )
        },
        |(cols, z, scratch), mut block| {
            let w = block[0].len();
            for (k, piece) in block.iter().enumerate() {
                for (c, v) in piece.iter().enumerate() {
                    cols[c * (m + 1) + k] = *v;
                }
            }
            let z = &mut z[..w * m];
            for c in 0..w {
                let x = &cols[c * (m + 1)..(c + 1) * (m + 1)];
                for k in 0..m {
                    let (a, b) = (x[k], x[m - k].conj());
                    z[c * m + k] = (a + b) + Complex::<f32>::i() * ((a - b) * twiddle[k]);
                }
            }
            fx.process_with_scratch(z, scratch);
            for (nn, piece) in block.iter_mut().take(m).enumerate() {
                for (c, v) in piece.iter_mut().enumerate() {
                    *v = z[c * m + nn];
                }
            }
        },
    );
}

/// Writes the `rows × cols` row-major matrix `a` into `b` as `cols × rows`.
fn transpose(a: &[Complex<f32>], b: &mut [Complex<f32>], rows: usize, cols: usize) {
    for r in 0..rows {
        for c in 0..cols {
            b[c * rows + r] = a[r * cols + c];
        }
    }
}

/// Reinterprets a vector of complex values as twice as many floats, without copying.
fn complex_to_floats(v: Vec<Complex<f32>>) -> Vec<f32> {
    let mut v = std::mem::ManuallyDrop::new(v);
    let (ptr, len, cap) = (v.as_mut_ptr(), v.len(), v.capacity());
    // SAFETY: `Complex<f32>` is `repr(C)` with two `f32` fields, so it has the size of two f32
    // and the same alignment; the allocation is handed over whole (same byte size and alignment
    // for deallocation) and the original vector is never dropped.
    unsafe { Vec::from_raw_parts(ptr.cast::<f32>(), 2 * len, 2 * cap) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct sum `Σ_m C(m) e^{+ik·x}` over the full spectrum rebuilt by Hermitian symmetry.
    fn direct(spec: &[Complex<f32>], n: [usize; 3], x: [usize; 3]) -> f64 {
        let [n1, n2, n3] = n;
        let mut s = 0.0;
        for m1 in 0..n1 {
            for m2 in 0..n2 {
                for m3 in 0..n3 {
                    let c = if m1 <= n1 / 2 {
                        spec[(m1 * n2 + m2) * n3 + m3]
                    } else {
                        spec[((n1 - m1) * n2 + (n2 - m2) % n2) * n3 + (n3 - m3) % n3].conj()
                    };
                    let ph = 2.0
                        * std::f64::consts::PI
                        * ((m1 * x[0]) as f64 / n1 as f64
                            + (m2 * x[1]) as f64 / n2 as f64
                            + (m3 * x[2]) as f64 / n3 as f64);
                    s += c.re as f64 * ph.cos() - c.im as f64 * ph.sin();
                }
            }
        }
        s
    }

    #[test]
    fn matches_the_direct_sum() {
        let n = [8, 6, 4];
        let (h, p) = (n[0] / 2 + 1, n[1] * n[2]);
        let mut spec: Vec<Complex<f32>> = (0..h * p)
            .map(|i| {
                Complex::new(
                    ((i * 37 % 11) as f32 - 5.0) / 7.0,
                    ((i * 13 % 7) as f32 - 3.0) / 5.0,
                )
            })
            .collect();
        // Make the planes m1 = 0 and N1/2 Hermitian.
        for m1 in [0, n[0] / 2] {
            for m2 in 0..n[1] {
                for m3 in 0..n[2] {
                    let (a, b) = (
                        (m1 * n[1] + m2) * n[2] + m3,
                        (m1 * n[1] + (n[1] - m2) % n[1]) * n[2] + (n[2] - m3) % n[2],
                    );
                    if a == b {
                        spec[a].im = 0.0;
                    } else if a < b {
                        spec[b] = spec[a].conj();
                    }
                }
            }
        }
        let real = inverse_real_3d(spec.clone(), n);
        assert_eq!(real.len(), n.iter().product::<usize>());
        for x in [[0, 0, 0], [1, 2, 3], [7, 5, 1], [4, 3, 2]] {
            let got = real[(x[0] * n[1] + x[1]) * n[2] + x[2]] as f64;
            let want = direct(&spec, n, x);
            assert!(
                (got - want).abs() < 1e-4 * (1.0 + want.abs()),
                "{x:?}: {got} vs {want}"
            );
        }
    }
}
