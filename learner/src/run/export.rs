//! `learner export-policy CHECKPOINT --out FILE`: the policy network of a checkpoint as a policy
//! weight file (`common::policy` format), the file `actor episode --controller policy --policy
//! FILE` runs.
//!
//! CHECKPOINT is a checkpoint folder (`runs/<name>/checkpoints/step_<N>/`) or a run folder, whose
//! newest checkpoint is taken. Only the networks are read, never the replay buffer.

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::records::dir::RunDir;

/// Arguments of `learner export-policy`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// A checkpoint folder, or a run folder (its newest checkpoint).
    pub checkpoint: PathBuf,
    /// The policy file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// The checkpoint folder `path` names: itself if it holds a checkpoint, else the newest
/// checkpoint of the run folder `path`.
pub fn checkpoint_folder(path: &Path) -> anyhow::Result<PathBuf> {
    if path.join("manifest.toml").is_file() {
        return Ok(path.to_path_buf());
    }
    RunDir::open(path)
        .with_context(|| {
            format!(
                "{} is neither a checkpoint nor a run folder",
                path.display()
            )
        })?
        .latest_checkpoint()?
        .with_context(|| format!("run folder {} has no checkpoint yet", path.display()))
}

/// Writes the policy network of the checkpoint at `checkpoint` to the policy file `out`; returns the
/// checkpoint folder used.
pub fn export_policy(checkpoint: &Path, out: &Path) -> anyhow::Result<PathBuf> {
    let folder = checkpoint_folder(checkpoint)?;
    let sac = crate::trainer::checkpoint::load_agent(&folder, tch::Device::Cpu)?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    common::policy::write_weights(out, &sac.policy.export())
        .with_context(|| format!("writing the policy file {}", out.display()))?;
    Ok(folder)
}

/// Runs `learner export-policy`.
pub fn run(args: &ExportArgs) -> anyhow::Result<()> {
    let folder = export_policy(&args.checkpoint, &args.out)?;
    println!(
        "wrote {} (policy of {})",
        args.out.display(),
        folder.display()
    );
    Ok(())
}
