//! Checkpoints: everything needed to resume the learner exactly where it stopped.
//!
//! A checkpoint is a folder holding
//! * `learner.safetensors`: `policy.*`, `critic.*`, `critic_target.*` (named parameter tensors),
//!   `log_alpha`, and the Adam moments `adam.{policy,critic,alpha}.{m,v}`;
//! * `manifest.toml`: format version, dimensions, the SAC config, update and Adam step counters and
//!   the position of the agent's ChaCha noise stream (seed, stream, word position);
//! * optionally `replay.safetensors` plus a `[replay]` manifest table: the buffer's columns, cursor and
//!   sampling stream.
//!
//! A checkpoint holds one agent (a population of one); format version 2 stores the policy's weights
//! with the member axis of `crate::trainer::sac::networks` (`[1, in, out]`), version 1 stored them
//! `[out, in]` and is not read.
//!
//! On the CPU a resumed learner continues bit-identically: N updates, save, load, N more updates give
//! the same parameters as 2N updates straight (test `learner/tests/checkpoint.rs`).

use std::path::{Path, PathBuf};

use common::transitions::Transitions;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Tensor};

use crate::trainer::replay::{ReplayBuffer, ReplayConfig, ReplayError};
use crate::trainer::sac::params::FlatParams;
use crate::trainer::sac::{Sac, SacConfig};

/// Version of the checkpoint layout this build writes and reads.
pub const CHECKPOINT_FORMAT_VERSION: u32 = 2;

/// Why a checkpoint could not be written or read back.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A file or folder operation failed.
    #[error("{action} {}: {error}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done ("writing", "reading", ...).
        action: &'static str,
        /// The I/O error.
        error: std::io::Error,
    },
    /// A tensor file could not be written or read.
    #[error("{action} {}: {error}", path.display())]
    Tensors {
        /// The safetensors file.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// libtorch's error.
        error: tch::TchError,
    },
    /// The manifest could not be serialised.
    #[error("writing {}: {error}", path.display())]
    ManifestWrite {
        /// The manifest file.
        path: PathBuf,
        /// The serialiser's error.
        error: toml::ser::Error,
    },
    /// The manifest is not valid TOML for this layout.
    #[error("parsing {}: {error}", path.display())]
    ManifestParse {
        /// The manifest file.
        path: PathBuf,
        /// The parser's error.
        error: toml::de::Error,
    },
    /// The checkpoint was written in another layout.
    #[error("{}: format_version {found}, this build reads {CHECKPOINT_FORMAT_VERSION}", path.display())]
    FormatVersion {
        /// The manifest file.
        path: PathBuf,
        /// The version it records.
        found: u32,
    },
    /// A tensor the agent needs is not in the file.
    #[error("{}: tensor {name} is missing", dir.display())]
    MissingTensor {
        /// The checkpoint folder.
        dir: PathBuf,
        /// The tensor.
        name: String,
    },
    /// A tensor of the wrong shape for the agent the manifest describes.
    #[error("{}: tensor {name} has shape {got:?}, expected {expected:?}", dir.display())]
    TensorShape {
        /// The checkpoint folder.
        dir: PathBuf,
        /// The tensor.
        name: String,
        /// Its shape in the file.
        got: Vec<i64>,
        /// The agent's shape.
        expected: Vec<i64>,
    },
    /// A replay column is not in the file.
    #[error("{}: replay column {name} is missing", dir.display())]
    MissingColumn {
        /// The checkpoint folder.
        dir: PathBuf,
        /// The column.
        name: String,
    },
    /// A recorded random-stream position cannot be decoded.
    #[error("rng {field}: {reason}")]
    Rng {
        /// `seed_hex` or `word_pos`.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The stored replay buffer does not fit its recorded configuration.
    #[error("{}: {error}", dir.display())]
    Replay {
        /// The checkpoint folder.
        dir: PathBuf,
        /// What does not fit.
        error: ReplayError,
    },
}

/// The TOML manifest.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    format_version: u32,
    obs_dim: usize,
    act_dim: usize,
    updates_done: u64,
    adam_steps: [u64; 3],
    rng: RngState,
    sac: SacConfig,
    replay: Option<ReplayManifest>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReplayManifest {
    config: ReplayConfig,
    len: usize,
    head: usize,
    inserted: u64,
    rng: RngState,
}

/// A ChaCha stream position; numbers as strings because TOML integers stop at 64 bits.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RngState {
    seed_hex: String,
    stream: u64,
    word_pos: String,
}

impl RngState {
    fn of(rng: &ChaCha8Rng) -> Self {
        let seed_hex = rng.get_seed().iter().map(|b| format!("{b:02x}")).collect();
        Self {
            seed_hex,
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    fn restore(&self) -> Result<ChaCha8Rng, CheckpointError> {
        use rand::SeedableRng;
        let bad = |field: &'static str, reason: String| CheckpointError::Rng { field, reason };
        if self.seed_hex.len() != 64 || !self.seed_hex.is_ascii() {
            return Err(bad("seed_hex", "must have 64 hex digits".into()));
        }
        let mut seed = [0u8; 32];
        for (i, byte) in seed.iter_mut().enumerate() {
            *byte = u8::from_str_radix(&self.seed_hex[2 * i..2 * i + 2], 16)
                .map_err(|e| bad("seed_hex", e.to_string()))?;
        }
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(self.stream);
        let word_pos = self
            .word_pos
            .parse()
            .map_err(|e: std::num::ParseIntError| bad("word_pos", e.to_string()))?;
        rng.set_word_pos(word_pos);
        Ok(rng)
    }
}

/// Saves the agent (and, if given, the replay buffer) into folder `dir`, creating it.
///
/// # Panics
/// If `sac` is a population of more than one member.
pub fn save(dir: &Path, sac: &Sac, replay: Option<&ReplayBuffer>) -> Result<(), CheckpointError> {
    assert_eq!(sac.members(), 1, "a checkpoint holds one agent");
    std::fs::create_dir_all(dir).map_err(|error| CheckpointError::Io {
        path: dir.to_path_buf(),
        action: "creating checkpoint folder",
        error,
    })?;
    let mut tensors: Vec<(String, Tensor)> = Vec::new();
    for (prefix, params) in [
        ("policy", &sac.policy.params),
        ("critic", &sac.critic.params),
        ("critic_target", &sac.critic_target.params),
    ] {
        tensors.extend(
            params
                .named()
                .into_iter()
                .map(|(name, t)| (format!("{prefix}.{name}"), t)),
        );
    }
    tensors.push(("log_alpha".into(), sac.log_alpha.shallow_clone()));
    for (name, opt) in [
        ("policy", &sac.policy_opt),
        ("critic", &sac.critic_opt),
        ("alpha", &sac.alpha_opt),
    ] {
        tensors.push((format!("adam.{name}.m"), opt.m.shallow_clone()));
        tensors.push((format!("adam.{name}.v"), opt.v.shallow_clone()));
    }
    write_tensors(&dir.join("learner.safetensors"), tensors)?;

    let replay_manifest = match replay {
        Some(buffer) => {
            let columns = Transitions::COLUMN_NAMES
                .iter()
                .zip(buffer.storage().columns());
            write_tensors(
                &dir.join("replay.safetensors"),
                columns
                    .map(|(n, c)| (n.to_string(), Tensor::from_slice(c)))
                    .collect(),
            )?;
            let (len, head, inserted, rng) = buffer.cursor();
            Some(ReplayManifest {
                config: buffer.config().clone(),
                len,
                head,
                inserted,
                rng: RngState::of(rng),
            })
        }
        None => None,
    };
    let manifest = Manifest {
        format_version: CHECKPOINT_FORMAT_VERSION,
        obs_dim: sac.obs_dim,
        act_dim: sac.act_dim,
        updates_done: sac.updates_done,
        adam_steps: [
            sac.policy_opt.steps,
            sac.critic_opt.steps,
            sac.alpha_opt.steps,
        ],
        rng: RngState::of(&sac.rngs[0]),
        sac: sac.config.clone(),
        replay: replay_manifest,
    };
    let path = dir.join("manifest.toml");
    let text = match toml::to_string(&manifest) {
        Ok(text) => text,
        Err(error) => return Err(CheckpointError::ManifestWrite { path, error }),
    };
    std::fs::write(&path, text).map_err(|error| CheckpointError::Io {
        path,
        action: "writing",
        error,
    })
}

/// Loads a checkpoint written by [`save`]; the replay buffer comes back when one was saved.
pub fn load(dir: &Path, device: Device) -> Result<(Sac, Option<ReplayBuffer>), CheckpointError> {
    let (sac, manifest) = load_networks(dir, device)?;
    let replay = match manifest.replay {
        Some(r) => Some(load_replay(dir, &sac, r)?),
        None => None,
    };
    Ok((sac, replay))
}

/// Loads only the agent (networks, α, optimiser state) of a checkpoint, not its replay buffer.
pub fn load_agent(dir: &Path, device: Device) -> Result<Sac, CheckpointError> {
    Ok(load_networks(dir, device)?.0)
}

/// The update count the checkpoint in `dir` was written at (only its manifest is read).
pub fn saved_updates(dir: &Path) -> Result<u64, CheckpointError> {
    Ok(read_manifest(dir)?.updates_done)
}

/// The manifest of the checkpoint in `dir`, of this format version.
fn read_manifest(dir: &Path) -> Result<Manifest, CheckpointError> {
    let path = dir.join("manifest.toml");
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(error) => {
            return Err(CheckpointError::Io {
                path,
                action: "reading",
                error,
            })
        }
    };
    let manifest: Manifest = match toml::from_str(&text) {
        Ok(manifest) => manifest,
        Err(error) => return Err(CheckpointError::ManifestParse { path, error }),
    };
    if manifest.format_version != CHECKPOINT_FORMAT_VERSION {
        return Err(CheckpointError::FormatVersion {
            path,
            found: manifest.format_version,
        });
    }
    Ok(manifest)
}

fn load_networks(dir: &Path, device: Device) -> Result<(Sac, Manifest), CheckpointError> {
    let manifest = read_manifest(dir)?;
    let mut sac = Sac::new(
        manifest.sac.clone(),
        manifest.obs_dim,
        manifest.act_dim,
        device,
    );
    let mut stored = read_tensors(&dir.join("learner.safetensors"))?;
    let mut take = |name: &str, into: &mut Tensor| -> Result<(), CheckpointError> {
        let src = stored
            .remove(name)
            .ok_or_else(|| CheckpointError::MissingTensor {
                dir: dir.to_path_buf(),
                name: name.to_string(),
            })?;
        if src.size() != into.size() {
            return Err(CheckpointError::TensorShape {
                dir: dir.to_path_buf(),
                name: name.to_string(),
                got: src.size(),
                expected: into.size(),
            });
        }
        tch::no_grad(|| into.copy_(&src));
        Ok(())
    };
    for (prefix, params) in [
        ("policy", &sac.policy.params),
        ("critic", &sac.critic.params),
        ("critic_target", &sac.critic_target.params),
    ] {
        load_params(params, prefix, &mut take)?;
    }
    take("log_alpha", &mut sac.log_alpha)?;
    for (name, opt) in [
        ("policy", &mut sac.policy_opt),
        ("critic", &mut sac.critic_opt),
        ("alpha", &mut sac.alpha_opt),
    ] {
        take(&format!("adam.{name}.m"), &mut opt.m)?;
        take(&format!("adam.{name}.v"), &mut opt.v)?;
    }
    [
        sac.policy_opt.steps,
        sac.critic_opt.steps,
        sac.alpha_opt.steps,
    ] = manifest.adam_steps;
    sac.updates_done = manifest.updates_done;
    sac.rngs = vec![manifest.rng.restore()?];
    Ok((sac, manifest))
}

fn load_replay(dir: &Path, sac: &Sac, r: ReplayManifest) -> Result<ReplayBuffer, CheckpointError> {
    let replay_path = dir.join("replay.safetensors");
    let mut cols = read_tensors(&replay_path)?;
    let mut column = |name: &str| -> Result<Vec<f32>, CheckpointError> {
        let t = cols
            .remove(name)
            .ok_or_else(|| CheckpointError::MissingColumn {
                dir: dir.to_path_buf(),
                name: name.to_string(),
            })?;
        Vec::<f32>::try_from(&t.view([-1])).map_err(|error| CheckpointError::Tensors {
            path: replay_path.clone(),
            action: "reading column of",
            error,
        })
    };
    let mut data = Transitions::new(sac.obs_dim, sac.act_dim);
    for (name, stored) in Transitions::COLUMN_NAMES.iter().zip(data.columns_mut()) {
        *stored = column(name)?;
    }
    let buffer = ReplayBuffer::restore(
        r.config,
        sac.obs_dim,
        sac.act_dim,
        data,
        (r.len, r.head, r.inserted, r.rng.restore()?),
    );
    buffer.map_err(|error| CheckpointError::Replay {
        dir: dir.to_path_buf(),
        error,
    })
}

fn load_params(
    params: &FlatParams,
    prefix: &str,
    take: &mut impl FnMut(&str, &mut Tensor) -> Result<(), CheckpointError>,
) -> Result<(), CheckpointError> {
    for (name, mut view) in params.named() {
        take(&format!("{prefix}.{name}"), &mut view)?;
    }
    Ok(())
}

fn write_tensors(path: &Path, tensors: Vec<(String, Tensor)>) -> Result<(), CheckpointError> {
    let cpu: Vec<(String, Tensor)> = tensors
        .into_iter()
        .map(|(n, t)| (n, t.detach().to_device(Device::Cpu).contiguous()))
        .collect();
    Tensor::write_safetensors(&cpu, path).map_err(|error| CheckpointError::Tensors {
        path: path.to_path_buf(),
        action: "writing",
        error,
    })
}

fn read_tensors(path: &Path) -> Result<std::collections::HashMap<String, Tensor>, CheckpointError> {
    let tensors = Tensor::read_safetensors(path).map_err(|error| CheckpointError::Tensors {
        path: path.to_path_buf(),
        action: "reading",
        error,
    })?;
    Ok(tensors.into_iter().collect())
}
