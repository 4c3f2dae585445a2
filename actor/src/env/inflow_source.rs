//! Where an episode's ambient wind comes from (docs/physics/mann-boxes.md,
//! "Sweeping through the farm"; docs/environment.md, "Reset" 1).
//!
//! An [`InflowSource`] turns an episode's [`Conditions`] (speed, TI, box reference) into one
//! [`InflowField`] instance; the environment hands the same `Arc` to the agent and the baseline
//! farm, so both see bit-identical ambient wind.
//!
//! [`MannSource`] (lazily, one box at a time) and [`LibrarySource`] (an opened [`BoxLibrary`]) give
//! the Mann boxes of the run's training and evaluation libraries, generated at the reference
//! `U = 10 m/s`, `TI = 0.05` (docs/physics/mann-boxes.md, "Parameters"); each episode rescales the
//! fluctuations by `TI·U / (TI_box·U_box)` (docs/physics/mann-boxes.md, "Scaling to the target
//! TI").

use std::fmt::Debug;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use super::conditions::{BoxRef, Conditions};
use super::error::EnvError;
use super::progress_bar;
use crate::physics::dwm::inflow::FluctuationField;
use crate::physics::dwm::{InflowField, SweptInflow, UniformInflow, WhiteNoiseField};
use crate::physics::turbulence::library::{self, BoxLibrary, MismatchPolicy, Role};
use crate::physics::turbulence::{BoxSpec, TurbulenceBox};

/// The ambient wind of one episode.
#[derive(Debug, Clone)]
pub struct EpisodeInflow {
    /// Ambient wind for both farms.
    pub inflow: Arc<dyn InflowField>,
}

/// Builds the inflow of an episode from its conditions.
pub trait InflowSource: Send + Sync + Debug {
    /// The inflow for `conditions`; an error names the box that cannot be provided.
    fn episode_inflow(&self, conditions: &Conditions) -> Result<EpisodeInflow, EnvError>;
}

/// Steady uniform wind `(U, 0, 0)`; only for [`BoxRef::Uniform`].
#[derive(Debug, Clone, Copy, Default)]
pub struct UniformSource;

impl InflowSource for UniformSource {
    fn episode_inflow(&self, conditions: &Conditions) -> Result<EpisodeInflow, EnvError> {
        if conditions.box_ref != BoxRef::Uniform {
            return Err(EnvError::NoLibrary(conditions.box_ref));
        }
        Ok(EpisodeInflow {
            inflow: Arc::new(UniformInflow {
                ws_ms: conditions.ws_ms,
            }),
        })
    }
}

/// Seeded white-noise turbulence of standard deviation `TI · U` per component on a lattice of
/// `cell_m` cells, one seed per box reference: a cheap stand-in for a Mann box in tests and
/// benchmarks (uniform for [`BoxRef::Uniform`]).
#[derive(Debug, Clone, Copy)]
pub struct WhiteNoiseSource {
    /// Base seed; box `i` of a library uses a seed derived from it.
    pub seed: u64,
    /// Cell size along (x, y, z), m.
    pub cell_m: [f64; 3],
}

impl InflowSource for WhiteNoiseSource {
    fn episode_inflow(&self, c: &Conditions) -> Result<EpisodeInflow, EnvError> {
        let box_seed = match c.box_ref {
            BoxRef::Uniform => return UniformSource.episode_inflow(c),
            BoxRef::Training(i) => 2 * i as u64,
            BoxRef::Evaluation(i) => 2 * i as u64 + 1,
        };
        let field = WhiteNoiseField {
            seed: self.seed.wrapping_add(box_seed),
            sigma_ms: c.ti * c.ws_ms,
            cell_m: self.cell_m,
        };
        Ok(EpisodeInflow {
            inflow: Arc::new(SweptInflow::new(c.ws_ms, Arc::new(field))),
        })
    }
}

/// Mann boxes of the training and evaluation libraries, generated on first use with the library's
/// seeds ([`library::box_seed`], from `env.boxes.seed`) and the default spec
/// (docs/physics/mann-boxes.md, "Parameters") on `n` grid points, so box `eval:i` here is box `i`
/// of the [`BoxLibrary`] of that seed. With a cache folder the boxes are stored there and
/// memory-mapped (shared with the library's cache); without one only the most recently used box
/// stays in memory (a full-size box holds 200 MB).
#[derive(Debug)]
pub struct MannSource {
    library_seed: u64,
    n: [usize; 3],
    cache_dir: Option<PathBuf>,
    recent: Mutex<Option<(BoxRef, Arc<TurbulenceBox>)>>,
}

impl MannSource {
    /// Boxes of the libraries seeded `library_seed` (`env.boxes.seed`) with `n` grid points,
    /// cached under `cache_dir` if given.
    pub fn new(library_seed: u64, n: [usize; 3], cache_dir: Option<PathBuf>) -> Self {
        Self {
            library_seed,
            n,
            cache_dir,
            recent: Mutex::new(None),
        }
    }

    /// The box of `box_ref` (at the reference speed and TI of docs/physics/mann-boxes.md,
    /// "Parameters").
    pub fn reference_box(&self, box_ref: BoxRef) -> Result<Arc<TurbulenceBox>, EnvError> {
        let (role, index) = match box_ref {
            BoxRef::Uniform => return Err(EnvError::UniformHasNoBox),
            BoxRef::Training(i) => (Role::Training, i),
            BoxRef::Evaluation(i) => (Role::Evaluation, i),
        };
        let mut recent = self.recent.lock().expect("box cache lock");
        if let Some((cached, tbox)) = recent.as_ref() {
            if *cached == box_ref {
                return Ok(tbox.clone());
            }
        }
        let spec = BoxSpec {
            seed: library::box_seed(self.library_seed, role, index),
            n: self.n,
            ..BoxSpec::default()
        };
        let tbox = Arc::new(match &self.cache_dir {
            Some(dir) => {
                let bar =
                    progress_bar::bar("box {prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
                        .with_prefix(box_ref.to_string());
                let tbox = library::load_or_generate(dir, &spec, MismatchPolicy::Regenerate, &bar)?;
                bar.finish_and_clear();
                tbox
            }
            None => TurbulenceBox::generate(&spec)?,
        });
        *recent = Some((box_ref, tbox.clone()));
        Ok(tbox)
    }
}

/// The boxes of an opened [`BoxLibrary`] (the actors' source: every box loaded once, mapped).
#[derive(Debug, Clone)]
pub struct LibrarySource {
    /// The run's library.
    pub library: Arc<BoxLibrary>,
}

impl LibrarySource {
    fn reference_box(&self, box_ref: BoxRef) -> Result<Arc<TurbulenceBox>, EnvError> {
        let (boxes, index, name) = match box_ref {
            BoxRef::Uniform => return Err(EnvError::UniformHasNoBox),
            BoxRef::Training(i) => (self.library.training(), i, "training"),
            BoxRef::Evaluation(i) => (self.library.evaluation(), i, "evaluation"),
        };
        boxes.get(index).cloned().ok_or(EnvError::MissingBox {
            box_ref,
            library: name,
            count: boxes.len(),
        })
    }
}

/// A box whose fluctuations are multiplied by a constant factor.
#[derive(Debug)]
struct ScaledField {
    tbox: Arc<TurbulenceBox>,
    factor: f64,
}

impl FluctuationField for ScaledField {
    fn fluctuation_ms(&self, box_m: [f64; 3]) -> [f64; 3] {
        self.tbox.fluctuation_ms(box_m).map(|v| v * self.factor)
    }
}

/// The inflow of `c` over `tbox` rescaled to the episode's `TI · U` (docs/physics/mann-boxes.md,
/// "Scaling to the target TI").
fn swept_box(c: &Conditions, tbox: Arc<TurbulenceBox>) -> Result<EpisodeInflow, EnvError> {
    let factor = tbox.amplitude_factor(c.ws_ms, c.ti)?;
    let field = Arc::new(ScaledField { tbox, factor });
    Ok(EpisodeInflow {
        inflow: Arc::new(SweptInflow::new(c.ws_ms, field)),
    })
}

impl InflowSource for MannSource {
    fn episode_inflow(&self, c: &Conditions) -> Result<EpisodeInflow, EnvError> {
        if c.box_ref == BoxRef::Uniform {
            return UniformSource.episode_inflow(c);
        }
        swept_box(c, self.reference_box(c.box_ref)?)
    }
}

impl InflowSource for LibrarySource {
    fn episode_inflow(&self, c: &Conditions) -> Result<EpisodeInflow, EnvError> {
        if c.box_ref == BoxRef::Uniform {
            return UniformSource.episode_inflow(c);
        }
        swept_box(c, self.reference_box(c.box_ref)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::EpisodeLength;
    use crate::physics::progress::Silent;

    fn conditions(box_ref: BoxRef, ws_ms: f64, ti: f64) -> Conditions {
        Conditions {
            ws_ms,
            wd_deg: 270.0,
            ti,
            box_ref,
            initial_yaw_deg: vec![0.0; 4],
            length: EpisodeLength::Seconds(60.0),
        }
    }

    #[test]
    fn lazy_boxes_are_the_library_boxes_rescaled_per_episode() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let n = [64, 16, 8];
        let template = BoxSpec {
            n,
            ..BoxSpec::default()
        };
        let library =
            BoxLibrary::open_sized(dir, 9, &template, MismatchPolicy::Error, [2, 1], &Silent)
                .expect("small library");
        let lazy = MannSource::new(9, n, None);
        let mapped = LibrarySource {
            library: Arc::new(library),
        };
        let p = [30.0, 400.0, 119.0];
        for box_ref in [BoxRef::Training(1), BoxRef::Evaluation(0)] {
            let a = lazy
                .episode_inflow(&conditions(box_ref, 12.0, 0.1))
                .unwrap();
            let b = mapped
                .episode_inflow(&conditions(box_ref, 12.0, 0.1))
                .unwrap();
            let c = lazy
                .episode_inflow(&conditions(box_ref, 10.0, 0.05))
                .unwrap();
            let (wa, wb, wc) = (
                a.inflow.wind_ms(p, 0.0),
                b.inflow.wind_ms(p, 0.0),
                c.inflow.wind_ms(p, 0.0),
            );
            assert_eq!(wa, wb);
            // 12 m/s at TI 0.1 has 2.4 times the fluctuation of the reference 10 m/s at 0.05.
            for k in 0..3 {
                let (fa, fc) = (wa[k] - [12.0, 0.0, 0.0][k], wc[k] - [10.0, 0.0, 0.0][k]);
                assert!(
                    (fa - 2.4 * fc).abs() < 1e-9 * fc.abs().max(1.0),
                    "{fa} vs {fc}"
                );
            }
        }
        let err = mapped
            .episode_inflow(&conditions(BoxRef::Evaluation(3), 10.0, 0.05))
            .unwrap_err();
        assert!(
            err.to_string().contains("evaluation library has 1 boxes"),
            "{err}"
        );
    }
}
