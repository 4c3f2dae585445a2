//! One child of a study: a `learner train` process for one launch (a run, or a population's
//! runs), with its own local actors and one libtorch thread. Starting it also prepares what a fresh
//! run takes from the study's other runs: a branch's checkpoint, or the demonstrations of a sibling
//! that collected the same ones.
//!
//! A child's stderr goes to `<run>/train.log` (appended across attempts); its stdout is read for
//! the `listening on` line, and its `Status` RPC for its step count. Children get SIGTERM when the
//! study stops (a signal, or the study process dying: `PR_SET_PDEATHSIG`), so an interrupted study
//! leaves runs that resume from their newest checkpoint.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

use anyhow::Context;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};

use super::Launch;
use crate::study::attempts::Attempt;
use crate::study::shared_demos;

/// How every child is started.
#[derive(Debug, Clone)]
pub struct ChildOptions {
    /// The `learner` binary.
    pub learner: PathBuf,
    /// The study folder (the children's `--runs-dir`).
    pub study_dir: PathBuf,
    /// Local actor processes per run.
    pub local_actors: usize,
    /// Listen address of each run's learner.
    pub listen: String,
}

/// A started child and the launches it trains.
pub(super) struct Running {
    /// The runs this child trains (one, or a population).
    pub(super) group: Vec<Launch>,
    /// The `learner train` process.
    pub(super) child: Child,
    /// Its learner's address, once its stdout has said it.
    address: Arc<Mutex<Option<String>>>,
    /// When this attempt started.
    pub(super) started: Instant,
    /// The same, seconds since the Unix epoch (for `study_runs.csv`).
    started_unix_s: u64,
}

impl Running {
    /// Prepares the group's fresh runs (branch checkpoints, borrowed demonstrations) and starts
    /// its child.
    pub(super) fn start(group: Vec<Launch>, options: &ChildOptions) -> anyhow::Result<Self> {
        let first = &group[0];
        let dir = options.study_dir.join(&first.run.name);
        let log_path = dir.join("train.log");
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .with_context(|| format!("opening {}", log_path.display()))?;
        for launch in &group {
            if let (Some(branch), false) = (&launch.run.branch, launch.resume) {
                let parent = options.study_dir.join(&branch.parent);
                let from = crate::study::branches::branch_checkpoint(&parent, branch.step)
                    .with_context(|| {
                        format!(
                            "run {} branches from {} at step {}, which has no checkpoint there \
                             (failed, or kept without checkpoints)",
                            launch.run.name, branch.parent, branch.step
                        )
                    })?;
                let root = options.study_dir.join(&launch.run.name);
                crate::run::branch::create_planned(&from, launch.run.config.clone(), &root)?;
            } else if !launch.resume {
                let borrowed =
                    shared_demos::borrow(&options.study_dir, &launch.run, &launch.demo_siblings)?;
                if let Some(from) = borrowed {
                    tracing::info!(run = %launch.run.name, %from, "demonstrations copied from a run that collected the same ones");
                }
            }
        }
        let mut command = Command::new(&options.learner);
        command.arg("train");
        if group.len() > 1 {
            command.arg("--population");
            for launch in &group {
                let member = options.study_dir.join(&launch.run.name);
                note_population_log(&member, &log_path)?;
                command.arg(member);
            }
        } else if first.resume || first.run.branch.is_some() {
            command.arg("--resume").arg(&dir);
        } else {
            command
                .arg("--config")
                .arg(dir.join("config.toml"))
                .arg("--runs-dir")
                .arg(&options.study_dir);
        }
        command
            .args(["--local-actors", &options.local_actors.to_string()])
            .args(["--listen", &options.listen, "--threads", "1"])
            .env("OMP_NUM_THREADS", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log))
            .kill_on_drop(true);
        // SAFETY: prctl is async-signal-safe and touches no memory of the parent.
        unsafe {
            command.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
        let mut child = command
            .spawn()
            .with_context(|| format!("starting {}", options.learner.display()))?;
        let address = Arc::new(Mutex::new(None));
        let stdout = child.stdout.take().context("child stdout")?;
        let (found, name) = (address.clone(), group_name(&group));
        tokio::spawn(async move {
            let mut lines = BufReader::new(stdout).lines();
            while let Ok(Some(line)) = lines.next_line().await {
                if let Some(addr) = line.strip_prefix("listening on ") {
                    *found.lock().expect("address lock") = Some(addr.trim().to_string());
                } else if line.starts_with("run finished:") {
                    tracing::info!(run = %name, "{line}");
                }
            }
        });
        tracing::info!(
            run = %group_name(&group),
            resume = group[0].resume,
            log = %log_path.display(),
            "run started"
        );
        let started_unix_s = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        Ok(Self {
            group,
            child,
            address,
            started: Instant::now(),
            started_unix_s,
        })
    }

    pub(super) fn steps_before(&self) -> u64 {
        self.group.iter().map(|l| l.env_steps_done).sum()
    }

    pub(super) fn total_steps(&self) -> u64 {
        self.group
            .iter()
            .map(|l| l.run.config.schedule.total_env_steps)
            .sum()
    }

    /// The group's online step count (its runs' sum) and phase from its learner's `Status` (what
    /// its checkpoints said, and "starting", until the learner answers).
    pub(super) async fn progress(&self) -> (u64, String) {
        let starting = (self.steps_before(), "starting".to_string());
        let address = self.address.lock().expect("address lock").clone();
        let Some(address) = address else {
            return starting;
        };
        let endpoint = format!("http://{address}");
        let status = tokio::time::timeout(Duration::from_secs(2), async {
            let mut client = common::proto::learner_client::LearnerClient::connect(endpoint)
                .await
                .ok()?;
            client
                .status(common::proto::StatusRequest::default())
                .await
                .ok()
                .map(|r| r.into_inner())
        })
        .await;
        match status {
            Ok(Some(reply)) => {
                let phase = common::proto::Phase::try_from(reply.phase)
                    .map_or("unknown", |p| p.as_str_name().trim_start_matches("PHASE_"));
                (reply.env_steps, phase.to_ascii_lowercase())
            }
            _ => starting,
        }
    }

    /// This attempt of every run of the group (a population's runs share its wall time).
    pub(super) fn attempts(&self, outcome: &str) -> Vec<Attempt> {
        self.group
            .iter()
            .map(|launch| Attempt {
                run: launch.run.name.clone(),
                started_unix_s: self.started_unix_s,
                wall_s: self.started.elapsed().as_secs_f64(),
                outcome: outcome.to_string(),
            })
            .collect()
    }
}

/// The runs of a group, for logs: `a`, or `a+b+c`.
pub(super) fn group_name(group: &[Launch]) -> String {
    let names: Vec<&str> = group.iter().map(|l| l.run.name.as_str()).collect();
    names.join("+")
}

/// Appends to a population member's `train.log` where its log is: the first member's.
fn note_population_log(member: &Path, log: &Path) -> anyhow::Result<()> {
    let own = member.join("train.log");
    if own == log {
        return Ok(());
    }
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&own)
        .with_context(|| format!("opening {}", own.display()))?;
    use std::io::Write;
    writeln!(
        file,
        "trained in a population; its log is {}",
        log.display()
    )
    .with_context(|| format!("writing {}", own.display()))
}
