//! Seed-free checks of the Mann box (docs/physics/mann-boxes.md, "Reference figures"): the ae of
//! spectral scaling, the expected σ of the box modes with and without the low-wavenumber
//! correction, the box's expected u spectrum against F11, and isotropy at Γ = 0. None of these
//! needs an FFT or noise.

use actor::physics::turbulence::amplitudes::BoxAmplitudes;
use actor::physics::turbulence::expectation::{expected_std, expected_u_spectrum};
use actor::physics::turbulence::scaling::{f11, spectral_ae};
use actor::physics::turbulence::spectrum::MannTensor;
use actor::physics::turbulence::{BoxSpec, MannParams};

fn spec(n: [usize; 3]) -> BoxSpec {
    BoxSpec {
        n,
        ..BoxSpec::default()
    }
}

fn assert_close(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got / want - 1.0).abs() <= rel,
        "{what}: {got} vs {want} (tolerance {rel})"
    );
}

#[test]
fn spectral_scaling_gives_the_reference_ae() {
    for (n, want) in [
        ([4096, 128, 32], 0.0115),
        ([4096, 64, 32], 0.0115),
        ([1024, 64, 32], 0.0122),
    ] {
        let ae = spectral_ae(&spec(n));
        println!("n {n:?}: ae {ae:.5}");
        assert_close(&format!("ae for {n:?}"), ae, want, 0.006);
    }
}

/// docs/physics/mann-boxes.md, "Reference figures", quotes the seed-free sums
/// σ = (0.479, 0.325, 0.217) with the correction and (0.467, 0.311, 0.229) without. They are those
/// of the (1024, 64, 32) box: they coincide with the reference generator's mean over seeds 1–8 for
/// that box, (0.480, 0.325, 0.218). For the default (4096, 128, 32) box the seed-free sum is
/// checked against the reference seed mean (0.479, 0.318, 0.212).
#[test]
#[allow(clippy::approx_constant)] // 0.318 is a figure of docs/physics/mann-boxes.md, not 1/π
fn seed_free_sigma_matches_the_reference_with_and_without_correction() {
    let narrow = spec([1024, 64, 32]);
    assert!(
        narrow.low_wavenumber_correction,
        "the correction must be on by default"
    );
    let without = BoxSpec {
        low_wavenumber_correction: false,
        ..narrow
    };
    let ae = spectral_ae(&narrow);
    let (s_with, s_without) = (expected_std(&narrow, ae), expected_std(&without, ae));
    println!("(1024, 64, 32): with {s_with:?}, without {s_without:?}");
    let default = spec([4096, 128, 32]);
    let s_default = expected_std(&default, spectral_ae(&default));
    println!("(4096, 128, 32): with {s_default:?}");
    for c in 0..3 {
        assert_close(
            &format!("σ[{c}] with correction"),
            s_with[c],
            [0.479, 0.325, 0.217][c],
            0.005,
        );
        assert_close(
            &format!("σ[{c}] without correction"),
            s_without[c],
            [0.467, 0.311, 0.229][c],
            0.005,
        );
        assert_close(
            &format!("σ[{c}] default box"),
            s_default[c],
            [0.479, 0.318, 0.212][c],
            0.006,
        );
    }
}

#[test]
fn box_spectrum_falls_below_f11_as_k1_approaches_the_transverse_cut() {
    let s = spec([4096, 128, 32]);
    let amps = BoxAmplitudes::new(&s, 1.0);
    let tensor = MannTensor::new(s.mann.l_m, s.mann.gamma);
    let dk1 = amps.dk()[0];
    for (k1, want) in [(0.01, 0.97), (0.03, 0.88), (0.1, 0.45), (0.3, 0.05)] {
        let m1 = (k1 / dk1).round() as usize;
        let ratio = expected_u_spectrum(&amps, s.n, m1) / f11(&tensor, m1 as f64 * dk1);
        println!("k1 {k1}: box/F11 {ratio:.3}");
        assert!(
            (ratio - want).abs() < 0.02,
            "k1 = {k1}: ratio {ratio} vs {want}"
        );
    }
}

#[test]
fn zero_shear_gives_isotropic_box_variances() {
    let iso = BoxSpec {
        n: [32, 32, 32],
        dx_m: [8.0, 8.0, 8.0],
        mann: MannParams {
            gamma: 0.0,
            ..MannParams::default()
        },
        low_wavenumber_correction: false,
        ..BoxSpec::default()
    };
    let s = expected_std(&iso, 1.0);
    println!("Γ = 0: {s:?}");
    assert_close("σ_v/σ_u", s[1], s[0], 1e-9);
    assert_close("σ_w/σ_u", s[2], s[0], 1e-9);
    let sheared = expected_std(
        &BoxSpec {
            mann: MannParams::default(),
            ..iso
        },
        1.0,
    );
    assert!(
        sheared[0] > 1.1 * sheared[2],
        "Γ = 3.9 must make u stronger than w: {sheared:?}"
    );
}
