//! Mann (1994) turbulence boxes: generation, TI scaling, sampling, caching and file exchange
//! (docs/physics/mann-boxes.md).
//!
//! A box is a frozen, periodic field of velocity fluctuations `u', v', w'` on an `N1 × N2 × N3`
//! grid with spacing `Δ`. The generator draws seeded complex noise, colours it with the amplitude
//! matrix of the sheared Mann tensor (docs/physics/mann-boxes.md, "Spectral tensor", [`spectrum`]),
//! corrects the lowest wavenumbers ("Low-wavenumber correction", [`low_wavenumber`]) and applies an
//! inverse real 3-D FFT ([`fft3`]). The result is scaled to a target turbulence intensity ("Scaling
//! to the target TI", [`scaling`]) and swept through the farm with Taylor's frozen-turbulence
//! hypothesis ("Sweeping through the farm", [`TurbulenceBox::swept_velocity_at`]).
//!
//! ```no_run
//! use actor::physics::turbulence::{BoxSpec, TurbulenceBox};
//! let spec = BoxSpec { seed: 1, ..BoxSpec::default() };
//! let tbox = TurbulenceBox::generate(&spec).unwrap();
//! let [u, v, w] = tbox.velocity_at(120.0, 40.0, 119.0);
//! # let _ = (u, v, w);
//! ```

pub mod amplitudes;
pub mod checksum;
pub mod error;
pub mod expectation;
pub mod fft3;
pub mod field;
pub mod generator;
pub mod hawc2;
pub mod library;
pub mod low_wavenumber;
pub mod params;
pub mod samples;
pub mod scaling;
pub mod spectrum;
pub mod stats;

pub use error::TurbulenceError;
pub use field::{BoxMeta, TurbulenceBox};
pub use library::{BoxLibrary, MismatchPolicy, Role};
pub use params::{BoxSpec, MannParams, ScalingMethod};
