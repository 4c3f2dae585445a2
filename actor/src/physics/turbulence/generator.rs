//! The Mann box generator (docs/physics/mann-boxes.md, "Generation", scaled as in
//! "Scaling to the target TI").
//!
//! 1. Wavenumbers `k1 = 2π m1/L1` (`m1 = 0…N1/2`), `k2 = 2π m2/L2`, `k3 = 2π m3/L3` in FFT order.
//! 2. Amplitudes `A(k) √(8π³/(L1 L2 L3)) √ae` ([`super::amplitudes`]), replaced near the origin
//!    by the corrected ones of [`super::low_wavenumber`] when the correction is on.
//! 3. Noise `n_j = a + ib`, `a, b ~ N(0, 1)`, from ChaCha8 seeded with the box seed, one stream
//!    per `m1` slab, drawn in `(m2, m3)` order: the box does not depend on the thread count.
//!    `C_i = (1/√2) Σ_j A_ij n_j`.
//! 4. Hermitian symmetry on the planes `m1 = 0, N1/2`: `C(m1, −m2, −m3) = conj C(m1, m2, m3)`,
//!    self-conjugate points real.
//! 5. The three half spectra are transformed one after the other in place ([`super::fft3`]):
//!    peak memory is about three f32 fields (`12 N1 N2 N3` bytes).
//! 6. Sample-std scaling, if chosen, multiplies all components by `TI·U / std(u')`.
//!
//! [`TurbulenceBox::generate`] (reporting no progress) is defined here too, so that the field type does
//! not depend on its generator.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use rustfft::num_complex::Complex;
use std::f64::consts::FRAC_1_SQRT_2;

use super::amplitudes::BoxAmplitudes;
use super::checksum::checksum_hex;
use super::error::TurbulenceError;
use super::fft3::inverse_real_3d;
use super::field::{BoxMeta, TurbulenceBox};
use super::params::{BoxSpec, ScalingMethod};
use super::samples::Samples;
use super::scaling::spectral_ae;
use super::stats::mean_std;
use crate::physics::progress::{Progress, Silent};

impl TurbulenceBox {
    /// Generates the box that `spec` describes (docs/physics/mann-boxes.md, "Generation" and
    /// "Scaling to the target TI"), reporting no progress.
    pub fn generate(spec: &BoxSpec) -> Result<Self, TurbulenceError> {
        generate(spec, &Silent)
    }
}

/// Generates the box of `spec`, reporting to `progress` (one unit per `m1` slab and per FFT).
pub fn generate(spec: &BoxSpec, progress: &dyn Progress) -> Result<TurbulenceBox, TurbulenceError> {
    spec.validate()?;
    let [n1, n2, n3] = spec.n;
    let (h, p) = (n1 / 2 + 1, n2 * n3);
    progress.begin((h + 3) as u64);
    progress.describe(&format!("seed {}: tensor", spec.seed));

    let ae_gen = match spec.scaling {
        ScalingMethod::Spectral => spectral_ae(spec),
        ScalingMethod::SampleStd => spec.mann.ae_initial,
    };
    let amps = BoxAmplitudes::new(spec, ae_gen);

    let zero = Complex::<f32>::default();
    let mut spectra = [vec![zero; h * p], vec![zero; h * p], vec![zero; h * p]];
    let [su, sv, sw] = &mut spectra;
    su.par_chunks_mut(p)
        .zip(sv.par_chunks_mut(p))
        .zip(sw.par_chunks_mut(p))
        .enumerate()
        .for_each_init(Vec::new, |a_slab, (m1, ((cu, cv), cw))| {
            amps.slab(m1, a_slab);
            let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
            rng.set_stream(m1 as u64);
            for m2 in 0..n2 {
                for m3 in 0..n3 {
                    let mut noise = [Complex::<f64>::default(); 3];
                    for z in &mut noise {
                        let re: f64 = StandardNormal.sample(&mut rng);
                        let im: f64 = StandardNormal.sample(&mut rng);
                        *z = Complex::new(re, im);
                    }
                    let i = m2 * n3 + m3;
                    let a = &a_slab[i];
                    for (c, row) in [&mut *cu, &mut *cv, &mut *cw].into_iter().zip(a) {
                        let s = (noise[0] * row[0] + noise[1] * row[1] + noise[2] * row[2])
                            * FRAC_1_SQRT_2;
                        c[i] = Complex::new(s.re as f32, s.im as f32);
                    }
                }
            }
            if m1 == 0 || m1 == n1 / 2 {
                for c in [cu, cv, cw] {
                    make_plane_hermitian(c, n2, n3);
                }
            }
            progress.advance(1);
        });

    let mut fields = Vec::with_capacity(3);
    for (name, s) in ["u", "v", "w"].iter().zip(spectra) {
        progress.describe(&format!("seed {}: FFT {name}", spec.seed));
        fields.push(inverse_real_3d(s, spec.n));
        progress.advance(1);
    }
    let mut fields: [Vec<f32>; 3] = fields.try_into().expect("three components");

    let (scale, ae) = match spec.scaling {
        ScalingMethod::Spectral => ((ae_gen / spec.mann.ae_initial).sqrt(), ae_gen),
        ScalingMethod::SampleStd => {
            let (_, std_u) = mean_std(&fields[0]);
            if std_u <= 0.0 {
                return Err(TurbulenceError::ZeroVariance);
            }
            let s = spec.target_sigma_ms() / std_u;
            for f in &mut fields {
                f.par_iter_mut()
                    .for_each(|x| *x = (f64::from(*x) * s) as f32);
            }
            (s, spec.mann.ae_initial * s * s)
        }
    };
    let checksums = fields.each_ref().map(|f| checksum_hex(f));
    let meta = BoxMeta {
        n: spec.n,
        dx_m: spec.dx_m,
        scale,
        ae: Some(ae),
        target_ti: Some(spec.target_ti),
        ws_ms: Some(spec.ws_ms),
        spec: Some(*spec),
        checksums: Some(checksums),
    };
    progress.describe(&format!("seed {}: done", spec.seed));
    TurbulenceBox::from_parts(meta, fields.map(Samples::Owned))
}

/// Makes one `(m2, m3)` plane Hermitian: the partner `(−m2, −m3)` of each point gets its
/// conjugate, self-conjugate points keep their real part only.
fn make_plane_hermitian(c: &mut [Complex<f32>], n2: usize, n3: usize) {
    for m2 in 0..n2 {
        for m3 in 0..n3 {
            let (a, b) = (m2 * n3 + m3, ((n2 - m2) % n2) * n3 + (n3 - m3) % n3);
            if a == b {
                c[a].im = 0.0;
            } else if a < b {
                c[b] = c[a].conj();
            }
        }
    }
}
