//! Where an episode's ambient wind comes from (physics.md §2.5, §6 "Reset" 1).
//!
//! An [`InflowSource`] turns an episode's [`Conditions`] (speed, TI, box reference) into one
//! [`Inflow`] instance; the environment hands the same `Arc` to the agent and the baseline farm, so
//! both see bit-identical ambient wind.

use std::fmt::Debug;
use std::sync::Arc;

use anyhow::bail;

use super::conditions::{BoxRef, Conditions};
use crate::dwm::{Inflow, SweptInflow, UniformInflow, WhiteNoiseField};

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
