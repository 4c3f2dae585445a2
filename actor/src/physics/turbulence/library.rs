//! The box library: 10 training and 6 evaluation boxes, generated once, cached on disk in the
//! HAWC2 layout of [`super::hawc2`] and memory-mapped (docs/physics/mann-boxes.md, "Box library
//! and cache"; docs/conventions.md, "Seeds and reproducibility"). The libraries have their own seed
//! (`env.boxes.seed`), not the run seed, so every run of a study meets the same inflows.
//!
//! Box `i` of a role gets the seed `splitmix64(splitmix64(library_seed) ⊕ tag(role) ⊕ i)`, so training and
//! evaluation seeds never coincide and a box can be regenerated anywhere from its id. The cache
//! entry of a spec is the directory `mann-<seed>-<params>` (hex; `params` hashes the JSON of the
//! rest of the spec). A hit is used only if its `box.json` records the same spec and every
//! component matches its recorded checksum; otherwise the entry is regenerated or reported,
//! as the [`MismatchPolicy`] says — never used silently. New entries are written to a temporary
//! directory and renamed into place, so a crash or a concurrent writer leaves no half box.

use common::seeds::splitmix64;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::error::TurbulenceError;
use super::field::TurbulenceBox;
use super::params::BoxSpec;
use super::{generator, hawc2};
use crate::physics::progress::{Prefixed, Progress};

/// Number of training boxes (sampled uniformly per episode).
pub const TRAINING_BOXES: usize = 10;
/// Number of evaluation boxes.
pub const EVALUATION_BOXES: usize = 6;

/// What a library box is used for; part of its seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Sampled by training episodes.
    Training,
    /// Reserved for evaluation episodes.
    Evaluation,
}

/// What to do when a cache entry exists but does not verify.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MismatchPolicy {
    /// Log a warning, delete the entry and generate the box again.
    #[default]
    Regenerate,
    /// Fail with an error naming the entry and the reason.
    Error,
}

/// Seed of box `index` of `role` in the libraries seeded by `library_seed`.
pub fn box_seed(library_seed: u64, role: Role, index: usize) -> u64 {
    let tag: u64 = match role {
        Role::Training => 0x7452_4149_4e00_0000,
        Role::Evaluation => 0x4556_414c_0000_0000,
    };
    splitmix64(splitmix64(library_seed) ^ tag ^ index as u64)
}

/// Cache directory name of the box of `spec`: `mann-<seed>-<hash of the other parameters>`.
pub fn box_id(spec: &BoxSpec) -> String {
    let params = serde_json::to_string(&BoxSpec { seed: 0, ..*spec }).expect("spec serialises");
    let hash = params.bytes().fold(0xCBF2_9CE4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01B3)
    });
    format!("mann-{:016x}-{hash:016x}", spec.seed)
}

/// The box of `spec` from the cache under `cache_dir`, generated and stored first if absent (or
/// if the entry does not verify and `policy` is [`MismatchPolicy::Regenerate`]). The returned
/// box is memory-mapped from the cache. A generation reports to `progress`.
pub fn load_or_generate(
    cache_dir: &Path,
    spec: &BoxSpec,
    policy: MismatchPolicy,
    progress: &dyn Progress,
) -> Result<TurbulenceBox, TurbulenceError> {
    let dir = cache_dir.join(box_id(spec));
    if dir.exists() {
        match verified(&dir, spec) {
            Ok(b) => return Ok(b),
            Err(e) if policy == MismatchPolicy::Error => {
                return Err(TurbulenceError::CacheMismatch {
                    dir,
                    reason: Box::new(e),
                });
            }
            Err(e) => {
                tracing::warn!(entry = %dir.display(), reason = %e, "regenerating turbulence box");
                std::fs::remove_dir_all(&dir)
                    .map_err(TurbulenceError::io(&dir, "cannot remove"))?;
            }
        }
    }
    let tbox = generator::generate(spec, progress)?;
    let tmp = cache_dir.join(format!(".{}.tmp-{}", box_id(spec), std::process::id()));
    hawc2::write(&tbox, &tmp)?;
    drop(tbox);
    if let Err(e) = std::fs::rename(&tmp, &dir) {
        // Another process may have stored the same box meanwhile; use theirs if it verifies.
        std::fs::remove_dir_all(&tmp).ok();
        if !dir.exists() {
            return Err(TurbulenceError::io(
                &dir,
                "cannot move the new box into place",
            )(e));
        }
    }
    verified(&dir, spec)
}

/// Opens a cache entry, requiring the recorded spec to equal `spec` and the checksums to match.
fn verified(dir: &Path, spec: &BoxSpec) -> Result<TurbulenceBox, TurbulenceError> {
    let meta = hawc2::read_meta(dir)?;
    if meta.spec.as_ref() != Some(spec) {
        return Err(TurbulenceError::SpecMismatch {
            recorded: format!("{:?}", meta.spec),
            expected: format!("{spec:?}"),
        });
    }
    hawc2::read(dir, true)
}

/// The training and evaluation boxes of one library seed, shared (`Arc`) by the farms that sweep them.
#[derive(Debug)]
pub struct BoxLibrary {
    training: Vec<Arc<TurbulenceBox>>,
    evaluation: Vec<Arc<TurbulenceBox>>,
    cache_dir: PathBuf,
}

impl BoxLibrary {
    /// Loads (generating where needed) the [`TRAINING_BOXES`] + [`EVALUATION_BOXES`] boxes of the
    /// libraries seeded `library_seed`, each with the parameters of `template` and its own seed;
    /// generations report to `progress`, described as `turbulence box i/n: …`.
    pub fn open(
        cache_dir: &Path,
        library_seed: u64,
        template: &BoxSpec,
        policy: MismatchPolicy,
        progress: &dyn Progress,
    ) -> Result<Self, TurbulenceError> {
        Self::open_sized(
            cache_dir,
            library_seed,
            template,
            policy,
            [TRAINING_BOXES, EVALUATION_BOXES],
            progress,
        )
    }

    /// As [`Self::open`] with `counts = [training, evaluation]` boxes (smaller libraries for tests).
    pub fn open_sized(
        cache_dir: &Path,
        library_seed: u64,
        template: &BoxSpec,
        policy: MismatchPolicy,
        counts: [usize; 2],
        progress: &dyn Progress,
    ) -> Result<Self, TurbulenceError> {
        template.validate()?;
        std::fs::create_dir_all(cache_dir)
            .map_err(TurbulenceError::io(cache_dir, "cannot create cache"))?;
        let total = counts[0] + counts[1];
        let mut boxes = Vec::with_capacity(total);
        for (role, count) in [(Role::Training, counts[0]), (Role::Evaluation, counts[1])] {
            for i in 0..count {
                let progress = Prefixed {
                    inner: progress,
                    prefix: format!("turbulence box {}/{total}", boxes.len() + 1),
                };
                let spec = BoxSpec {
                    seed: box_seed(library_seed, role, i),
                    ..*template
                };
                boxes.push(Arc::new(load_or_generate(
                    cache_dir, &spec, policy, &progress,
                )?));
            }
        }
        let evaluation = boxes.split_off(counts[0]);
        Ok(Self {
            training: boxes,
            evaluation,
            cache_dir: cache_dir.to_path_buf(),
        })
    }

    /// The training boxes.
    pub fn training(&self) -> &[Arc<TurbulenceBox>] {
        &self.training
    }

    /// The evaluation boxes.
    pub fn evaluation(&self) -> &[Arc<TurbulenceBox>] {
        &self.evaluation
    }

    /// The cache directory the boxes are mapped from.
    pub fn cache_dir(&self) -> &Path {
        &self.cache_dir
    }
}
