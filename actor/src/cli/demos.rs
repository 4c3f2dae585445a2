//! `actor demos`: expert demonstrations on sampled training conditions, for behaviour cloning.
//!
//! Episode `k` draws its conditions from the run seed and `k` (docs/environment.md,
//! "Training sampling"), the expert (Serial-Refine on the true inflow, once per episode) steers the
//! agent farm, and every step `(s, a, r, s', truncated)` is appended to `OUT/demos.bin` in the
//! [`common::demos`] format. `OUT/env.toml` records the environment config the observations belong
//! to, and `OUT/episodes.csv` the conditions and the gain of every episode. A progress bar shows
//! episodes and steps per second on a terminal; otherwise one line per finished episode goes to
//! stderr.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use common::csv_rows::{columns_of, display, RowWriter};
use common::demos::DemoWriter;
use common::transitions::Transitions;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::farm_args::EnvArgs;
use crate::env::conditions::{episode_seed, sample_training};
use crate::env::controllers::{ExpertController, SerialRefineSetpoints};
use crate::env::runner::{record_step, run_episode};
use crate::physics::optimize;

/// Arguments of `actor demos`.
#[derive(Debug, clap::Args)]
pub struct DemosArgs {
    /// Number of episodes.
    #[arg(long, default_value_t = 10)]
    pub episodes: u64,
    /// Id of the first episode (ids continue from it; the run seed and the id fix the conditions).
    #[arg(long, default_value_t = 0)]
    pub first_episode: u64,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Environment settings.
    #[command(flatten)]
    pub env: EnvArgs,
}

/// One row of `episodes.csv`: an episode's conditions and the expert's gain.
#[derive(Debug, Clone, Default, Serialize)]
struct EpisodeRow {
    episode: u64,
    #[serde(serialize_with = "display")]
    ws_ms: f64,
    #[serde(serialize_with = "display")]
    wd_deg: f64,
    #[serde(rename = "box")]
    box_ref: String,
    steps: usize,
    #[serde(serialize_with = "display")]
    gain_pct: f64,
}

/// Runs `actor demos`.
pub fn run(args: DemosArgs) -> anyhow::Result<()> {
    let config = args.env.config()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    std::fs::write(args.out.join("env.toml"), config.to_toml_string())
        .with_context(|| format!("writing {}", args.out.join("env.toml").display()))?;
    let mut env = args.env.build(config.clone())?;
    let mut expert = ExpertController::new(Arc::new(SerialRefineSetpoints {
        expert: optimize::SteadyExpert::default(),
        layout: env.layout().clone(),
        turbine: env.turbine().clone(),
    }));
    let ids: Vec<u64> = (args.first_episode..args.first_episode + args.episodes).collect();
    let cases: Vec<_> = ids
        .iter()
        .map(|&id| sample_training(&config, args.env.seed, id))
        .collect();
    let total: usize = cases.iter().map(|c| env.episode_steps(c)).sum();
    let path = args.out.join("demos.bin");
    let mut writer = DemoWriter::create(&path, config.observation_dim(), config.action_dim())?;
    let bar = ProgressBar::new(total as u64).with_style(
        ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} steps, {per_sec}, {elapsed} (eta {eta})",
        )
        .expect("valid template"),
    );
    let table_path = args.out.join("episodes.csv");
    let mut table = RowWriter::new(
        Vec::new(),
        &table_path.display().to_string(),
        &columns_of::<EpisodeRow>(),
    )?;
    for (k, (id, conditions)) in ids.iter().zip(&cases).enumerate() {
        bar.set_message(format!("episode {}/{}", k + 1, ids.len()));
        let mut episode = Transitions::new(config.observation_dim(), config.action_dim());
        let seed = episode_seed(args.env.seed, *id);
        let summary = run_episode(
            &mut env,
            &mut expert,
            seed,
            conditions,
            |obs, action, step| {
                record_step(&mut episode, obs, action, step);
                bar.inc(1);
            },
        )
        .with_context(|| format!("episode {id}"))?;
        writer.append(&episode)?;
        if bar.is_hidden() {
            eprintln!(
                "episode {}/{}: U {:.2} m/s, wd {:.1}°, box {}, {} steps, gain {:+.2} %, {:.0} steps/s",
                k + 1,
                ids.len(),
                conditions.ws_ms,
                conditions.wd_deg,
                conditions.box_ref,
                summary.steps,
                summary.gain_pct,
                bar.position() as f64 / bar.elapsed().as_secs_f64()
            );
        }
        table.row(&EpisodeRow {
            episode: *id,
            ws_ms: conditions.ws_ms,
            wd_deg: conditions.wd_deg,
            box_ref: conditions.box_ref.to_string(),
            steps: summary.steps,
            gain_pct: summary.gain_pct,
        })?;
    }
    writer.finish()?;
    bar.finish_and_clear();
    std::fs::write(&table_path, table.into_inner()?)
        .with_context(|| format!("writing {}", table_path.display()))?;
    println!(
        "wrote {} episodes, {total} steps to {}",
        ids.len(),
        path.display()
    );
    Ok(())
}
