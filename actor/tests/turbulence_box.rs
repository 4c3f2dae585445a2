//! Generated Mann boxes against their seed-free expectations (docs/physics/mann-boxes.md,
//! "Reference figures"): zero mean, σ averaged over seeds, the u spectrum along x, exact std
//! scaling, bit-identical regeneration whatever the thread count, and periodic trilinear sampling.

use actor::physics::turbulence::amplitudes::BoxAmplitudes;
use actor::physics::turbulence::expectation::expected_std;
use actor::physics::turbulence::scaling::spectral_ae;
use actor::physics::turbulence::stats::mean_std;
use actor::physics::turbulence::{BoxSpec, ScalingMethod, TurbulenceBox};
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

fn small(n: [usize; 3], seed: u64) -> BoxSpec {
    BoxSpec {
        n,
        seed,
        ..BoxSpec::default()
    }
}

#[test]
fn mean_over_seeds_matches_the_seed_free_sigma_and_the_mean_is_zero() {
    const SEEDS: u64 = 8;
    let mut sum = [0.0; 3];
    for seed in 1..=SEEDS {
        let b = TurbulenceBox::generate(&small([1024, 64, 32], seed)).unwrap();
        for (c, s) in sum.iter_mut().enumerate() {
            let (mean, std) = mean_std(b.component(c));
            assert!(mean.abs() < 1e-5, "seed {seed} component {c}: mean {mean}");
            *s += std;
        }
    }
    let mean_sigma = sum.map(|s| s / SEEDS as f64);
    let spec = small([1024, 64, 32], 1);
    let expected = expected_std(&spec, spectral_ae(&spec));
    println!("seed mean σ {mean_sigma:?}, seed-free {expected:?}");
    // Single seeds scatter by ±10 % in u (a few low modes carry the variance), less in v and w.
    for (c, tol) in [0.05, 0.03, 0.03].iter().enumerate() {
        let rel = mean_sigma[c] / expected[c] - 1.0;
        assert!(
            rel.abs() < *tol,
            "component {c}: seed mean {} vs expected {} ({rel:+.3})",
            mean_sigma[c],
            expected[c]
        );
    }
}

/// The mean periodogram of u along x over all (y, z) lines and several seeds, summed over k1
/// bands, against the box's own expected spectrum; the tolerance is 4 standard deviations of the
/// band sum (each mode's `|C|²` is exponential), computed from the same expectation.
#[test]
fn u_spectrum_along_x_follows_the_expected_box_spectrum() {
    let n = [1024, 64, 32];
    let seeds = [11u64, 12, 13];
    let [n1, n2, n3] = n;
    let mut power = vec![0.0f64; n1 / 2];
    let fft = FftPlanner::<f32>::new().plan_fft_forward(n1);
    for seed in seeds {
        let b = TurbulenceBox::generate(&small(n, seed)).unwrap();
        let u = b.component(0);
        let mut line = vec![Complex::<f32>::default(); n1];
        for j in 0..n2 * n3 {
            for (i, v) in line.iter_mut().enumerate() {
                *v = Complex::new(u[i * n2 * n3 + j], 0.0);
            }
            fft.process(&mut line);
            for (m1, p) in power.iter_mut().enumerate().skip(1) {
                *p += f64::from(line[m1].norm_sqr());
            }
        }
    }
    // Σ_lines |U(m1)|² = N1² N2 N3 Σ_{m2,m3} |C(m1, m2, m3)|² for each seed.
    let norm = (n1 * n1 * n2 * n3 * seeds.len()) as f64;
    let spec = small(n, 1);
    let amps = BoxAmplitudes::new(&spec, spectral_ae(&spec));
    let dk1 = amps.dk()[0];
    for (lo, hi) in [(0.01, 0.03), (0.03, 0.1), (0.1, 0.3)] {
        let (mut sample, mut expected, mut var) = (0.0, 0.0, 0.0);
        let band = ((lo / dk1).ceil() as usize)..((hi / dk1).floor() as usize);
        for (m1, p1) in power.iter().enumerate().take(band.end).skip(band.start) {
            sample += p1 / norm;
            for m2 in 0..n2 {
                for m3 in 0..n3 {
                    let p: f64 = amps.at(m1, m2, m3)[0].iter().map(|x| x * x).sum();
                    expected += p;
                    var += p * p / seeds.len() as f64;
                }
            }
        }
        let (ratio, tol) = (sample / expected, 4.0 * var.sqrt() / expected);
        println!("k1 in [{lo}, {hi}]: sample/expected {ratio:.3} (tolerance {tol:.3})");
        assert!(
            (ratio - 1.0).abs() < tol,
            "k1 in [{lo}, {hi}]: ratio {ratio}, tolerance {tol}"
        );
    }
}

#[test]
fn std_scaling_hits_the_target_exactly() {
    let spec = BoxSpec {
        n: [256, 32, 16],
        scaling: ScalingMethod::SampleStd,
        ..small([256, 32, 16], 3)
    };
    let b = TurbulenceBox::generate(&spec).unwrap();
    let (_, std_u) = mean_std(b.component(0));
    assert!((std_u - 0.5).abs() < 1e-5, "σ_u = {std_u}");
    let meta = b.meta();
    let ae = meta.ae.unwrap();
    assert!((ae - 0.1 * meta.scale * meta.scale).abs() < 1e-12 && meta.target_ti == Some(0.05));
}

#[test]
fn same_seed_gives_a_bit_identical_box_whatever_the_thread_count() {
    let spec = small([256, 32, 16], 7);
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| TurbulenceBox::generate(&spec).unwrap())
    };
    let (a, b, c) = (
        on(1),
        on(3),
        TurbulenceBox::generate(&BoxSpec { seed: 8, ..spec }).unwrap(),
    );
    for comp in 0..3 {
        let bits = |x: &TurbulenceBox| {
            x.component(comp)
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(
            bits(&a),
            bits(&b),
            "component {comp} differs between 1 and 3 threads"
        );
        assert_ne!(
            bits(&a),
            bits(&c),
            "component {comp}: seeds 7 and 8 gave the same box"
        );
    }
    assert_eq!(a.meta(), b.meta());
}

#[test]
fn sampling_wraps_periodically_and_interpolates_trilinearly() {
    let b = TurbulenceBox::generate(&small([64, 16, 8], 5)).unwrap();
    let [n1, n2, n3] = b.n();
    let [dx, dy, dz] = b.dx_m();
    let [lx, ly, lz] = b.lengths_m();
    let at = |c: usize, i: usize, j: usize, k: usize| {
        b.component(c)[((i % n1) * n2 + j % n2) * n3 + k % n3]
    };
    // Grid points reproduce the samples, also one period away in any direction.
    for (i, j, k) in [(0, 0, 0), (5, 3, 2), (63, 15, 7)] {
        let (x, y, z) = (i as f64 * dx, j as f64 * dy, k as f64 * dz);
        for shift in [[0.0, 0.0, 0.0], [lx, -ly, 2.0 * lz], [-3.0 * lx, ly, -lz]] {
            let v = b.velocity_at(x + shift[0], y + shift[1], z + shift[2]);
            for (c, got) in v.iter().enumerate() {
                assert!(
                    (got - at(c, i, j, k)).abs() < 1e-5,
                    "grid point ({i},{j},{k}) shift {shift:?}"
                );
            }
        }
    }
    // Across the seam x = Lx the field is the straight line from the last plane to the first.
    let (y, z) = (2.0 * dy, 3.0 * dz);
    for t in [0.0, 0.25, 0.5, 0.999_999] {
        let v = b.velocity_at(lx - dx + t * dx, y, z);
        for (c, got) in v.iter().enumerate() {
            let want = (1.0 - t as f32) * at(c, n1 - 1, 2, 3) + t as f32 * at(c, 0, 2, 3);
            assert!(
                (got - want).abs() < 1e-4,
                "seam t = {t} component {c}: {got} vs {want}"
            );
        }
    }
    // A point inside a cell is the trilinear blend of its 8 corners.
    let (fx, fy, fz) = (0.3, 0.6, 0.2);
    let v = b.velocity_at(
        (10.0 + fx) * dx,
        (n2 as f64 - 1.0 + fy) * dy,
        (4.0 + fz) * dz,
    );
    for (c, got) in v.iter().enumerate() {
        let mut want = 0.0f64;
        for (di, wx) in [(0, 1.0 - fx), (1, fx)] {
            for (dj, wy) in [(0, 1.0 - fy), (1, fy)] {
                for (dk, wz) in [(0, 1.0 - fz), (1, fz)] {
                    want += wx * wy * wz * f64::from(at(c, 10 + di, n2 - 1 + dj, 4 + dk));
                }
            }
        }
        assert!(
            (f64::from(*got) - want).abs() < 1e-5,
            "cell blend component {c}"
        );
    }
    // Taylor sweeping is the lookup at x − U t.
    assert_eq!(
        b.swept_velocity_at(500.0, 30.0, 40.0, 12.5, 10.0),
        b.velocity_at(375.0, 30.0, 40.0)
    );
}
