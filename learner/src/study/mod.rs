//! `learner study`: the paper's study from one config: every pretraining level × seed as an
//! ordinary run under `runs/<name>/<level>-s<seed>/`; `main` then writes the report of a finished
//! study (`crate::report`, above this module).
//!
//! * [`file`]: a study file: the base run config and its `[study]` table ([`config`]: levels,
//!   seeds, arms, report choices).
//! * [`plan`]: the runs, their configs and where each stands on disk.
//! * [`runner`]: the runs as `learner train` child processes, K at a time, progress and ETA.
//! * [`attempts`]: `study_runs.csv`, every attempt of a run with its wall time and outcome.
//! * [`groups`]: with `--population P`, the runs in groups that train as one population each.
//! * [`emit`]: the same study as Slurm or Kubernetes jobs.
//! * [`shared_demos`]: runs that collect the same demonstrations (the arms of one seed) share them.
//! * [`branches`]: arms whose runs start from a checkpoint of an earlier arm's runs.
//!
//! The study folder holds `study.toml` (the config as used), one folder per run, `box-cache/`
//! (the turbulence boxes every run shares), `study_runs.csv` (every attempt's wall time) and the
//! report's files (`crate::report`). Running the same command again skips finished runs and
//! resumes interrupted ones from their newest checkpoint; a run interrupted before its first
//! checkpoint starts again, reusing its demonstrations.

pub mod attempts;
pub mod branches;
pub mod config;
pub mod emit;
pub mod file;
pub mod groups;
pub mod plan;
pub mod runner;
pub mod shared_demos;

use std::path::PathBuf;

use anyhow::{bail, Context};

use crate::run::run_state::{run_state, RunState};
use crate::study::file::StudyFile;
use runner::{ChildOptions, Launch, Work};

/// Arguments of `learner study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Run config with a `[study]` table (its defaults: levels 0, 10, 50, 200 × seeds 1–5).
    #[arg(long)]
    pub config: PathBuf,
    /// Runs at a time (with `--population`: populations at a time).
    #[arg(long, default_value_t = 1)]
    pub parallel: usize,
    /// Train up to P runs as one population each: one learner process and one pool of local
    /// actors per group, the agents' networks stacked (docs/training.md, "Populations"). Runs
    /// go together when they differ only in seed, arm label and demonstration level. Default 1:
    /// every run its own learner.
    #[arg(long, default_value_t = 1)]
    pub population: usize,
    /// Local actor processes per run.
    #[arg(long, default_value_t = 1)]
    pub local_actors: usize,
    /// Folder that holds study folders.
    #[arg(long, default_value = "runs")]
    pub runs_dir: PathBuf,
    /// Listen address of each run's learner (port 0: a free port each).
    #[arg(long, default_value = "127.0.0.1:0")]
    pub listen: String,
    /// Only the run of this index (0-based, seed-major; the emitted cluster jobs use it).
    #[arg(long)]
    pub run: Option<usize>,
    /// Write cluster jobs instead of running: `--emit slurm DIR` or `--emit k8s DIR`.
    #[arg(long, num_args = 2, value_names = ["KIND", "DIR"])]
    pub emit: Option<Vec<String>>,
    /// Kubernetes: actor pods per run (a Deployment and a Service per run) instead of local actors.
    #[arg(long)]
    pub remote_actors: Option<usize>,
    /// Kubernetes: the learner image (`deploy/build-images.sh`; it holds the `actor` binary too,
    /// for local actors).
    #[arg(long, default_value = "windfarm-learner:latest")]
    pub image: String,
    /// Kubernetes: the actor image, for the pods of `--remote-actors`.
    #[arg(long, default_value = "windfarm-actor:latest")]
    pub actor_image: String,
}

/// How `learner study` ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StudyOutcome {
    /// Every run of the study has finished: its folder, ready for the report.
    Finished(PathBuf),
    /// Runs remain: a stop was requested, `--run N` ran one run, or `--emit` wrote jobs.
    Unfinished,
}

/// Runs `learner study` until every run has finished or `shutdown`.
pub async fn study(
    args: StudyArgs,
    shutdown: impl std::future::Future<Output = ()>,
) -> anyhow::Result<StudyOutcome> {
    let config = StudyFile::from_file(&args.config)?;
    let runs = plan::plan(&config)?;
    if let Some(emit) = &args.emit {
        let options = emit::EmitOptions {
            local_actors: args.local_actors,
            remote_actors: args.remote_actors,
            image: args.image.clone(),
            actor_image: args.actor_image.clone(),
        };
        let dir = PathBuf::from(&emit[1]);
        match emit[0].as_str() {
            "slurm" => emit::slurm(&dir, &config, &runs, &options)?,
            "k8s" | "kubernetes" => emit::kubernetes(&dir, &config, &runs, &options)?,
            other => bail!("--emit {other}: expected slurm or k8s"),
        }
        println!(
            "wrote the {} jobs of {} runs to {}",
            emit[0],
            runs.len(),
            dir.display()
        );
        return Ok(StudyOutcome::Unfinished);
    }
    let fixed_port = !args.listen.ends_with(":0");
    if fixed_port && args.parallel > 1 && args.run.is_none() {
        bail!(
            "--listen {} with --parallel {}: parallel runs need port 0",
            args.listen,
            args.parallel
        );
    }
    let study_dir = plan::study_dir(&args.runs_dir, &config);
    std::fs::create_dir_all(&study_dir)
        .with_context(|| format!("creating {}", study_dir.display()))?;
    std::fs::write(study_dir.join("study.toml"), config.to_toml_string())?;
    let selected: Vec<&plan::PlannedRun> = match args.run {
        Some(index) => vec![runs.get(index).with_context(|| {
            format!(
                "--run {index}: the study has {} runs (0..{})",
                runs.len(),
                runs.len()
            )
        })?],
        None => runs.iter().collect(),
    };
    let mut launches = Vec::new();
    let mut work = Work {
        total_steps: 0,
        done_before: 0,
    };
    for run in selected {
        let dir = study_dir.join(&run.name);
        let total = run.config.schedule.total_env_steps;
        work.total_steps += total;
        match run_state(&dir, total)? {
            RunState::Finished => {
                tracing::info!(run = %run.name, "finished already; skipped");
                work.done_before += total;
            }
            RunState::Interrupted { env_steps } => {
                tracing::info!(run = %run.name, env_steps, "interrupted; resuming from its newest checkpoint");
                work.done_before += env_steps;
                let latest = crate::records::dir::RunDir::open(&dir)?
                    .latest_checkpoint()?
                    .context("an interrupted run has a checkpoint")?;
                launches.push(Launch {
                    run: run.clone(),
                    resume: true,
                    env_steps_done: env_steps,
                    updates_done: crate::trainer::checkpoint::saved_updates(&latest)?,
                    demo_siblings: Vec::new(),
                });
            }
            RunState::Fresh => {
                plan::prepare_fresh(&dir, run)?;
                launches.push(Launch {
                    run: run.clone(),
                    resume: false,
                    env_steps_done: 0,
                    updates_done: 0,
                    demo_siblings: shared_demos::siblings(run, &runs),
                });
            }
        }
    }
    let options = ChildOptions {
        learner: std::env::current_exe().context("locating the learner binary")?,
        study_dir: study_dir.clone(),
        local_actors: args.local_actors,
        listen: args.listen.clone(),
    };
    let to_run = launches.len();
    let launches = groups::group(launches, args.population);
    tracing::info!(
        study = %study_dir.display(),
        runs = runs.len(),
        to_run,
        learners = launches.len(),
        parallel = args.parallel,
        "study"
    );
    let attempts_csv = study_dir.join("study_runs.csv");
    let attempts = runner::run_all(
        launches,
        args.parallel,
        &options,
        work,
        &attempts_csv,
        shutdown,
    )
    .await?;
    let failed: Vec<&str> = attempts
        .iter()
        .filter(|a| a.outcome.starts_with("failed"))
        .map(|a| a.run.as_str())
        .collect();
    if !failed.is_empty() {
        bail!("runs failed: {} (see their train.log)", failed.join(", "));
    }
    if attempts.iter().any(|a| a.outcome == "interrupted") {
        return Ok(StudyOutcome::Unfinished);
    }
    if args.run.is_some() {
        println!(
            "run finished; once every run is, `learner report {}` draws the report",
            study_dir.display()
        );
        return Ok(StudyOutcome::Unfinished);
    }
    Ok(StudyOutcome::Finished(study_dir))
}
