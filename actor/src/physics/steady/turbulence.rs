//! Crespo–Hernández wake-added turbulence with the disc-overlap weight
//! (docs/physics/steady-wake.md, "Crespo–Hernández added turbulence").
//!
//! A source adds `TI_add = 0.73 a(Ct)^{0.8325} TI^{−0.0325} (dw/D)^{−0.32}` at `dw > 0` downstream,
//! with `TI` the ambient turbulence intensity and `a(Ct)` the induction polynomial of
//! docs/physics/turbine.md, "Induction". The destination sees it weighted by `A`, the fraction of
//! its rotor disc inside the wake circle of radius `2σ` around the deflected wake centre, and
//! combines sources as
//! `TI_j = √(TI² + max_i (A_ij TI_add,ij)²)`.
//!
//! The formula factors into an ambient, a source and a distance term, so that a farm computes each
//! once where it can.

use std::f64::consts::PI;

/// Coefficient of the Crespo–Hernández formula.
const COEFFICIENT: f64 = 0.73;

/// The ambient factor `0.73 TI^{−0.0325}`.
pub fn ambient_factor(ambient_ti: f64) -> f64 {
    COEFFICIENT * ambient_ti.powf(-0.0325)
}

/// The source factor `a^{0.8325}` for induction `a`.
pub fn source_factor(induction: f64) -> f64 {
    induction.max(0.0).powf(0.8325)
}

/// The distance factor `(dw/D)^{−0.32}` for `x_d = dw/D > 0`.
pub fn distance_factor(x_d: f64) -> f64 {
    x_d.powf(-0.32)
}

/// The Crespo–Hernández added turbulence intensity.
pub fn added_ti(induction: f64, ambient_ti: f64, x_d: f64) -> f64 {
    ambient_factor(ambient_ti) * source_factor(induction) * distance_factor(x_d)
}

/// Fraction of a disc of radius `rotor_m` that lies inside a circle of radius `wake_m` whose centre
/// is `distance_m` away (circle–circle intersection area over the disc area).
pub fn overlap_fraction(rotor_m: f64, wake_m: f64, distance_m: f64) -> f64 {
    let d = distance_m.abs();
    if d >= rotor_m + wake_m {
        return 0.0;
    }
    if d <= (wake_m - rotor_m).abs() {
        let inner = rotor_m.min(wake_m);
        return inner * inner / (rotor_m * rotor_m);
    }
    let (r1, r2) = (rotor_m, wake_m);
    let angle1 = ((d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1))
        .clamp(-1.0, 1.0)
        .acos();
    let angle2 = ((d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2))
        .clamp(-1.0, 1.0)
        .acos();
    let kite = ((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))
        .max(0.0)
        .sqrt();
    (r1 * r1 * angle1 + r2 * r2 * angle2 - 0.5 * kite) / (PI * r1 * r1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_limits_and_half_plane() {
        assert_eq!(overlap_fraction(1.0, 3.0, 0.5), 1.0);
        assert_eq!(overlap_fraction(1.0, 0.5, 0.1), 0.25);
        assert_eq!(overlap_fraction(1.0, 1.0, 2.0), 0.0);
        // A huge wake circle whose edge passes through the rotor centre covers about half of it.
        let half = overlap_fraction(1.0, 1e3, 1e3);
        assert!((half - 0.5).abs() < 1e-3, "{half}");
        // Two unit circles one radius apart: the lens area is 2π/3 − √3/2.
        let lens = overlap_fraction(1.0, 1.0, 1.0);
        let expected = (2.0 * PI / 3.0 - 3f64.sqrt() / 2.0) / PI;
        assert!((lens - expected).abs() < 1e-12);
    }

    #[test]
    fn added_turbulence_formula() {
        let ti = added_ti(0.25, 0.05, 5.0);
        let expected = 0.73 * 0.25f64.powf(0.8325) * 0.05f64.powf(-0.0325) * 5f64.powf(-0.32);
        assert!((ti - expected).abs() < 1e-15);
        assert!(added_ti(0.25, 0.05, 10.0) < ti);
    }
}
