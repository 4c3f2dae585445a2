//! Checkpoints: everything needed to resume the learner exactly where it stopped.
//!
//! A checkpoint is a folder holding
//! * `learner.safetensors`: `actor.*`, `critic.*`, `critic_target.*` (named parameter tensors),
//!   `log_alpha`, and the Adam moments `adam.{actor,critic,alpha}.{m,v}`;
//! * `manifest.toml`: format version, dimensions, the SAC config, update and Adam step counters and
//!   the position of the agent's ChaCha noise stream (seed, stream, word position);
//! * optionally `replay.safetensors` plus a `[replay]` manifest table: the buffer's columns, cursor and
//!   sampling stream.
//!
//! On the CPU a resumed learner continues bit-identically: N updates, save, load, N more updates give
//! the same parameters as 2N updates straight (test `learner/tests/checkpoint.rs`).

use std::path::Path;

use anyhow::{bail, ensure, Context, Result};
use common::transitions::Transitions;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Tensor};

use crate::trainer::replay::{ReplayBuffer, ReplayConfig};
use crate::trainer::sac::networks::FlatParams;
use crate::trainer::sac::{Sac, SacConfig};

/// Version of the checkpoint layout this build writes and reads.
pub const CHECKPOINT_FORMAT_VERSION: u32 = 1;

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

    fn restore(&self) -> Result<ChaCha8Rng> {
        use rand::SeedableRng;
        ensure!(
            self.seed_hex.len() == 64,
            "rng seed_hex must have 64 hex digits"
        );
        let mut seed = [0u8; 32];
        for (i, byte) in seed.iter_mut().enumerate() {
            *byte =
                u8::from_str_radix(&self.seed_hex[2 * i..2 * i + 2], 16).context("rng seed_hex")?;
        }
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(self.word_pos.parse().context("rng word_pos")?);
        Ok(rng)
    }
}

/// Saves the agent (and, if given, the replay buffer) into folder `dir`, creating it.
pub fn save(dir: &Path, sac: &Sac, replay: Option<&ReplayBuffer>) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating checkpoint folder {}", dir.display()))?;
    let mut tensors: Vec<(String, Tensor)> = Vec::new();
    for (prefix, params) in [
        ("actor", &sac.actor.params),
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
        ("actor", &sac.actor_opt),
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
            sac.actor_opt.steps,
            sac.critic_opt.steps,
            sac.alpha_opt.steps,
        ],
        rng: RngState::of(&sac.rng),
        sac: sac.config.clone(),
        replay: replay_manifest,
    };
    let path = dir.join("manifest.toml");
    std::fs::write(&path, toml::to_string(&manifest)?)
        .with_context(|| format!("writing {}", path.display()))
}

/// Loads a checkpoint written by [`save`]; the replay buffer comes back when one was saved.
pub fn load(dir: &Path, device: Device) -> Result<(Sac, Option<ReplayBuffer>)> {
    let path = dir.join("manifest.toml");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let manifest: Manifest =
        toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    if manifest.format_version != CHECKPOINT_FORMAT_VERSION {
        bail!(
            "{}: format_version {}, this build reads {CHECKPOINT_FORMAT_VERSION}",
            path.display(),
            manifest.format_version
        );
    }
    let mut sac = Sac::new(manifest.sac, manifest.obs_dim, manifest.act_dim, device);
    let mut stored = read_tensors(&dir.join("learner.safetensors"))?;
    let mut take = |name: &str, into: &mut Tensor| -> Result<()> {
        let src = stored
            .remove(name)
            .with_context(|| format!("{}: tensor {name} is missing", dir.display()))?;
        ensure!(
            src.size() == into.size(),
            "{}: tensor {name} has shape {:?}, expected {:?}",
            dir.display(),
            src.size(),
            into.size()
        );
        tch::no_grad(|| into.copy_(&src));
        Ok(())
    };
    for (prefix, params) in [
        ("actor", &sac.actor.params),
        ("critic", &sac.critic.params),
        ("critic_target", &sac.critic_target.params),
    ] {
        load_params(params, prefix, &mut take)?;
    }
    take("log_alpha", &mut sac.log_alpha)?;
    for (name, opt) in [
        ("actor", &mut sac.actor_opt),
        ("critic", &mut sac.critic_opt),
        ("alpha", &mut sac.alpha_opt),
    ] {
        take(&format!("adam.{name}.m"), &mut opt.m)?;
        take(&format!("adam.{name}.v"), &mut opt.v)?;
    }
    [
        sac.actor_opt.steps,
        sac.critic_opt.steps,
        sac.alpha_opt.steps,
    ] = manifest.adam_steps;
    sac.updates_done = manifest.updates_done;
    sac.rng = manifest.rng.restore()?;

    let replay = match manifest.replay {
        Some(r) => {
            let mut cols = read_tensors(&dir.join("replay.safetensors"))?;
            let mut column = |name: &str| -> Result<Vec<f32>> {
                let t = cols.remove(name).with_context(|| {
                    format!("{}: replay column {name} is missing", dir.display())
                })?;
                Ok(Vec::<f32>::try_from(&t.view([-1]))?)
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
            Some(buffer.map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?)
        }
        None => None,
    };
    Ok((sac, replay))
}

fn load_params(
    params: &FlatParams,
    prefix: &str,
    take: &mut impl FnMut(&str, &mut Tensor) -> Result<()>,
) -> Result<()> {
    for (name, mut view) in params.named() {
        take(&format!("{prefix}.{name}"), &mut view)?;
    }
    Ok(())
}

fn write_tensors(path: &Path, tensors: Vec<(String, Tensor)>) -> Result<()> {
    let cpu: Vec<(String, Tensor)> = tensors
        .into_iter()
        .map(|(n, t)| (n, t.detach().to_device(Device::Cpu).contiguous()))
        .collect();
    Tensor::write_safetensors(&cpu, path).with_context(|| format!("writing {}", path.display()))
}

fn read_tensors(path: &Path) -> Result<std::collections::HashMap<String, Tensor>> {
    let tensors =
        Tensor::read_safetensors(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(tensors.into_iter().collect())
}
