//! `flow.png`: the hub-height wake field of an evaluation episode at a chosen time, with the
//! policy's yaws. The learner does not link the physics, so the `actor` binary draws it: the
//! stored yaws of the episode (its series file) are written as a time-series CSV and replayed by
//! `actor episode --controller replay --flow` in the same case and box, up to the chosen time.
//! The episode is deterministic, so the replay is the stored episode (to float precision).

use std::path::Path;
use std::process::Command;

use anyhow::{bail, Context};

use crate::records::config::RunConfig;
use crate::records::series::EpisodeSeries;

/// Writes the yaws of `episode` as the CSV `actor episode --replay` reads.
pub fn write_yaw_csv(path: &Path, episode: &EpisodeSeries, turbines: usize) -> anyhow::Result<()> {
    let mut writer =
        csv::Writer::from_path(path).with_context(|| format!("writing {}", path.display()))?;
    let mut header = vec!["step".to_string()];
    header.extend((0..turbines).map(|i| format!("yaw_t{i}_deg")));
    writer.write_record(&header)?;
    for (step, yaws) in episode.yaw_deg.chunks(turbines.max(1)).enumerate() {
        let mut record = vec![step.to_string()];
        record.extend(yaws.iter().map(|y| y.to_string()));
        writer.write_record(&record)?;
    }
    writer.flush()?;
    Ok(())
}

/// Replays `episode` of a run with config `config` up to `time_s` and draws its flow field to
/// `out`; `box_cache` is the folder of the run's turbulence boxes; `scratch` holds the replay's
/// input files.
pub fn draw(
    out: &Path,
    config: &RunConfig,
    episode: &EpisodeSeries,
    time_s: f64,
    box_cache: &Path,
    scratch: &Path,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(scratch).with_context(|| format!("creating {}", scratch.display()))?;
    let env_toml = scratch.join("env.toml");
    std::fs::write(&env_toml, config.env.to_toml_string())
        .with_context(|| format!("writing {}", env_toml.display()))?;
    let yaws = scratch.join("yaws.csv");
    write_yaw_csv(&yaws, episode, config.env.n_turbines())?;
    let dt = config.env.timing.dt_env_s;
    let steps = ((time_s / dt).round() as usize).clamp(1, episode.meta.steps.max(1));
    let binary = crate::run::local_actors::actor_binary()?;
    let output = Command::new(&binary)
        .arg("episode")
        .arg("--config")
        .arg(&env_toml)
        .args(["--controller", "replay", "--baseline", "zero"])
        .arg("--replay")
        .arg(&yaws)
        .args(["--ws", &episode.meta.ws_ms.to_string()])
        .args(["--wd", &episode.meta.wd_deg.to_string()])
        .args(["--ti", &config.env.evaluation.ti.to_string()])
        .args(["--box", &episode.meta.box_id])
        .args(["--duration", &(steps as f64 * dt).to_string()])
        .args(["--seed", &config.seed.to_string()])
        .arg("--box-cache")
        .arg(box_cache)
        .arg("--flow")
        .arg(out)
        .output()
        .with_context(|| format!("running {}", binary.display()))?;
    if !output.status.success() {
        bail!(
            "flow figure: `actor episode --controller replay` failed ({}): {}",
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    Ok(())
}
