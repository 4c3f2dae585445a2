//! Where an episode's ambient wind comes from (physics.md §2.5, §6 "Reset" 1).
//!
//! An [`InflowSource`] turns an episode's [`Conditions`] (speed, TI, box reference) into one
//! [`Inflow`] instance; the environment hands the same `Arc` to the agent and the baseline farm, so
//! both see bit-identical ambient wind.
//!
//! [`MannSource`] generates the Mann boxes of the training and evaluation libraries from the run
//! seed (box `i` of each library has its own derived seed) at the reference `U = 10 m/s`, `TI = 0.05`
//! and rescales their fluctuations by `TI·U / (TI_box·U_box)` for each episode (§2.4).

use std::fmt::Debug;
use std::sync::{Arc, Mutex};

use anyhow::bail;

use super::conditions::{episode_seed, BoxRef, Conditions};
use crate::dwm::inflow::FluctuationField;
use crate::dwm::setup::box_spec;
use crate::dwm::{Inflow, SweptInflow, UniformInflow, WhiteNoiseField};
use crate::turbulence::TurbulenceBox;

/// The ambient wind of one episode.
#[derive(Debug, Clone)]
pub struct EpisodeInflow {
    /// Ambient wind for both farms.
    pub inflow: Arc<dyn Inflow>,
}

/// Builds the inflow of an episode from its conditions.
pub trait InflowSource: Send + Sync + Debug {
    /// The inflow for `conditions`; an error names the box that cannot be provided.
    fn episode_inflow(&self, conditions: &Conditions) -> anyhow::Result<EpisodeInflow>;
}

/// Steady uniform wind `(U, 0, 0)`; only for [`BoxRef::Uniform`].
#[derive(Debug, Clone, Copy, Default)]
pub struct UniformSource;

impl InflowSource for UniformSource {
    fn episode_inflow(&self, conditions: &Conditions) -> anyhow::Result<EpisodeInflow> {
        if conditions.box_ref != BoxRef::Uniform {
            bail!(
                "box {}: this environment has no turbulence library (uniform inflow only)",
                conditions.box_ref
            );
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
    fn episode_inflow(&self, c: &Conditions) -> anyhow::Result<EpisodeInflow> {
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

/// Reference speed and TI at which library boxes are generated, before per-episode rescaling.
const REFERENCE_WS_MS: f64 = 10.0;
const REFERENCE_TI: f64 = 0.05;

/// Mann boxes of the run's training and evaluation libraries, generated on first use. The most
/// recently used box stays in memory (a full-size box holds 200 MB).
#[derive(Debug)]
pub struct MannSource {
    run_seed: u64,
    n: [usize; 3],
    cache: Mutex<Option<(BoxRef, Arc<TurbulenceBox>)>>,
}

impl MannSource {
    /// Libraries of the run seeded `run_seed`, boxes of `n` grid points (§2.2 spacing).
    pub fn new(run_seed: u64, n: [usize; 3]) -> Self {
        Self {
            run_seed,
            n,
            cache: Mutex::new(None),
        }
    }

    /// The generator seed of library box `box_ref` in the run seeded `run_seed`.
    pub fn box_seed(run_seed: u64, box_ref: BoxRef) -> u64 {
        let stream = match box_ref {
            BoxRef::Uniform => 0,
            BoxRef::Training(i) => 1 << 32 | i as u64,
            BoxRef::Evaluation(i) => 2 << 32 | i as u64,
        };
        episode_seed(run_seed, stream)
    }

    /// The box of `box_ref` at the reference speed and TI.
    pub fn reference_box(&self, box_ref: BoxRef) -> anyhow::Result<Arc<TurbulenceBox>> {
        let mut cache = self.cache.lock().expect("box cache lock");
        if let Some((cached, tbox)) = cache.as_ref() {
            if *cached == box_ref {
                return Ok(tbox.clone());
            }
        }
        let seed = Self::box_seed(self.run_seed, box_ref);
        let spec = box_spec(seed, REFERENCE_WS_MS, REFERENCE_TI, Some(self.n));
        tracing::info!(
            "generating Mann box {box_ref} (seed {seed}, {:?} points)",
            self.n
        );
        let tbox = Arc::new(TurbulenceBox::generate(&spec)?);
        *cache = Some((box_ref, tbox.clone()));
        Ok(tbox)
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

impl InflowSource for MannSource {
    fn episode_inflow(&self, c: &Conditions) -> anyhow::Result<EpisodeInflow> {
        if c.box_ref == BoxRef::Uniform {
            return UniformSource.episode_inflow(c);
        }
        let tbox = self.reference_box(c.box_ref)?;
        let factor = c.ti * c.ws_ms / (REFERENCE_TI * REFERENCE_WS_MS);
        let field = Arc::new(ScaledField { tbox, factor });
        Ok(EpisodeInflow {
            inflow: Arc::new(SweptInflow::new(c.ws_ms, field)),
        })
    }
}
