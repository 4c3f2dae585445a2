//! Runs a study's runs as `learner train` child processes, K at a time, each with its own local
//! actors and one libtorch thread, and shows the study's progress and ETA. A launch is one run, or
//! with `--population` a group of runs that one child trains as a population
//! (`learner train --population`, [`crate::study::groups`]); its log is then the first run's.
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
use common::shutdown::{send_signal, Signal};
use serde::{Deserialize, Serialize};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};

use crate::study::plan::PlannedRun;
use crate::study::shared_demos;

/// Seconds between progress lines.
const PROGRESS_EVERY: Duration = Duration::from_secs(10);

/// Seconds between looks at a running sibling's demonstrations while every queued run waits for
/// them.
const WAIT_FOR_DEMOS_POLL: Duration = Duration::from_secs(5);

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

/// A run to start: fresh (from its `config.toml`) or resumed.
#[derive(Debug, Clone)]
pub struct Launch {
    /// The run.
    pub run: PlannedRun,
    /// Resume from the newest checkpoint.
    pub resume: bool,
    /// Environment steps already done (its checkpoint's).
    pub env_steps_done: u64,
    /// Updates its checkpoint holds (0 for a fresh run): a population resumes together.
    pub updates_done: u64,
    /// For a fresh run, the runs that collect the same demonstrations
    /// ([`crate::study::shared_demos`]); empty for a resumed one, which has its own.
    pub demo_siblings: Vec<String>,
}

/// One attempt of a run, as `study_runs.csv` records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    /// Run folder name.
    pub run: String,
    /// Start, seconds since the Unix epoch.
    pub started_unix_s: u64,
    /// Wall time of the attempt, s.
    pub wall_s: f64,
    /// `finished`, `interrupted` or `failed (<status>)`.
    pub outcome: String,
}

struct Running {
    /// The runs this child trains (one, or a population).
    group: Vec<Launch>,
    child: Child,
    address: Arc<Mutex<Option<String>>>,
    started: Instant,
    started_unix_s: u64,
}

impl Running {
    fn start(group: Vec<Launch>, options: &ChildOptions) -> anyhow::Result<Self> {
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

    /// Online steps done before this attempt, all runs of the group together.
    fn steps_before(&self) -> u64 {
        self.group.iter().map(|l| l.env_steps_done).sum()
    }

    /// Online steps of the whole group.
    fn total_steps(&self) -> u64 {
        self.group
            .iter()
            .map(|l| l.run.config.schedule.total_env_steps)
            .sum()
    }

    /// The group's online step count (its runs' sum) and phase from its learner's `Status` (what
    /// its checkpoints said, and "starting", until the learner answers).
    async fn progress(&self) -> (u64, String) {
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
    fn attempts(&self, outcome: &str) -> Vec<Attempt> {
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
fn group_name(group: &[Launch]) -> String {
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

/// The study's total work in environment steps and what was done before this invocation.
#[derive(Debug, Clone, Copy)]
pub struct Work {
    /// Steps of every run of the study.
    pub total_steps: u64,
    /// Steps done before this invocation started (finished runs and checkpoints).
    pub done_before: u64,
}

/// Runs `launches` (each group by one child), `parallel` at a time, until all have ended or
/// `shutdown` resolves (then every child gets SIGTERM). Every attempt is appended to
/// `attempts_csv` as it ends, and returned.
pub async fn run_all(
    launches: Vec<Vec<Launch>>,
    parallel: usize,
    options: &ChildOptions,
    work: Work,
    attempts_csv: &Path,
    shutdown: impl std::future::Future<Output = ()>,
) -> anyhow::Result<Vec<Attempt>> {
    let mut queue: std::collections::VecDeque<Vec<Launch>> = launches.into();
    let mut running: Vec<Running> = Vec::new();
    let mut attempts = Vec::new();
    let (started, mut last_line) = (Instant::now(), Instant::now());
    let mut finished_steps = 0u64;
    tokio::pin!(shutdown);
    let mut next_look = Instant::now();
    loop {
        while running.len() < parallel.max(1) && Instant::now() >= next_look {
            let running_names: Vec<&str> = running
                .iter()
                .flat_map(|r| r.group.iter().map(|l| l.run.name.as_str()))
                .collect();
            let Some(position) = next_ready(&queue, &running_names, &options.study_dir) else {
                // Everything queued waits for a sibling's demonstrations: look again later
                // (reading their files every 200 ms would be wasted work).
                next_look = Instant::now() + WAIT_FOR_DEMOS_POLL;
                break;
            };
            let launch = queue.remove(position).expect("a queued position");
            running.push(Running::start(launch, options)?);
        }
        if running.is_empty() && queue.is_empty() {
            return Ok(attempts);
        }
        let mut index = 0;
        while index < running.len() {
            match running[index].child.try_wait()? {
                Some(status) => {
                    let done = running.swap_remove(index);
                    let name = group_name(&done.group);
                    let outcome = if status.success() {
                        finished_steps += done.total_steps() - done.steps_before();
                        tracing::info!(run = %name, wall_s = done.started.elapsed().as_secs_f64(), "run finished");
                        "finished".to_string()
                    } else {
                        tracing::error!(run = %name, %status, "run failed; see its train.log");
                        format!("failed ({status})")
                    };
                    let ended = done.attempts(&outcome);
                    record_attempts(attempts_csv, &ended)?;
                    attempts.extend(ended);
                }
                None => index += 1,
            }
        }
        if last_line.elapsed() >= PROGRESS_EVERY {
            last_line = Instant::now();
            progress_line(&running, &queue, work, finished_steps, started).await;
        }
        tokio::select! {
            () = &mut shutdown => {
                tracing::info!("study stopping on signal; run it again to resume");
                let mut interrupted = Vec::new();
                for mut r in running {
                    if let Some(pid) = r.child.id() {
                        // Not reaped yet (`id()` is `None` after that), so the id is still its.
                        let _ = send_signal(pid, Signal::Terminate);
                    }
                    let _ = tokio::time::timeout(Duration::from_secs(30), r.child.wait()).await;
                    interrupted.extend(r.attempts("interrupted"));
                }
                record_attempts(attempts_csv, &interrupted)?;
                attempts.extend(interrupted);
                return Ok(attempts);
            }
            () = tokio::time::sleep(Duration::from_millis(200)) => {}
        }
    }
}

/// The first group of `queue` that may start now: none of its fresh runs has a sibling among
/// `running` that is still collecting the demonstrations it would copy
/// ([`shared_demos::collecting_sibling`]), and each of its fresh branches has its parent's
/// checkpoint (or a parent that will never make one: neither running nor queued, so that the
/// start fails with the reason instead of waiting forever). `None` when the queue is empty or
/// every group waits.
fn next_ready(
    queue: &std::collections::VecDeque<Vec<Launch>>,
    running: &[&str],
    study_dir: &Path,
) -> Option<usize> {
    let queued = |name: &str| {
        running.contains(&name) || queue.iter().any(|g| g.iter().any(|l| l.run.name == name))
    };
    queue.iter().position(|group| {
        group.iter().all(|launch| {
            if let (Some(branch), false) = (&launch.run.branch, launch.resume) {
                let parent = study_dir.join(&branch.parent);
                return crate::study::branches::branch_checkpoint(&parent, branch.step).is_some()
                    || !queued(&branch.parent);
            }
            launch.resume
                || shared_demos::collecting_sibling(
                    study_dir,
                    &launch.run,
                    &launch.demo_siblings,
                    running.iter().copied(),
                )
                .is_none()
        })
    })
}

async fn progress_line(
    running: &[Running],
    queue: &std::collections::VecDeque<Vec<Launch>>,
    work: Work,
    finished_steps: u64,
    started: Instant,
) {
    let mut done_now = work.done_before + finished_steps;
    let mut parts = Vec::new();
    for r in running {
        let (steps, phase) = r.progress().await;
        done_now += steps - r.steps_before().min(steps);
        parts.push(format!(
            "{} {phase} {steps}/{}",
            group_name(&r.group),
            r.total_steps()
        ));
    }
    let this_session = done_now.saturating_sub(work.done_before) as f64;
    let rate = this_session / started.elapsed().as_secs_f64().max(1e-9);
    let left = work.total_steps.saturating_sub(done_now) as f64;
    let eta = if rate > 0.0 {
        format!("{:.0} min", left / rate / 60.0)
    } else {
        "unknown".into()
    };
    tracing::info!(
        "study: {:.0} % of the training steps ({done_now}/{}), running [{}], {} waiting, ETA {eta} (training steps only; evaluation rounds add to it)",
        100.0 * done_now as f64 / work.total_steps.max(1) as f64,
        work.total_steps,
        parts.join(", "),
        queue.iter().map(Vec::len).sum::<usize>()
    );
}

/// Appends `attempts` to the study's `study_runs.csv`, holding an exclusive lock on the file while
/// it writes: `learner study --run N` processes of one study (the emitted cluster jobs, or runs
/// started by hand beside the study) may end at the same time.
pub fn record_attempts(path: &Path, attempts: &[Attempt]) -> anyhow::Result<()> {
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    file.lock()
        .with_context(|| format!("locking {}", path.display()))?;
    // Under the lock, so that of two writers only the first writes the header.
    let empty = file.metadata()?.len() == 0;
    let mut writer = csv::WriterBuilder::new()
        .has_headers(empty)
        .from_writer(&file);
    for attempt in attempts {
        writer.serialize(attempt)?;
    }
    writer.flush()?;
    drop(writer);
    file.unlock()
        .with_context(|| format!("unlocking {}", path.display()))
}

/// Every attempt recorded in `study_runs.csv` (none if the file is absent).
pub fn read_attempts(path: &Path) -> anyhow::Result<Vec<Attempt>> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    reader
        .deserialize()
        .map(|row| row.with_context(|| format!("{}: a malformed row", path.display())))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attempts_append_and_read_back() {
        let dir_tmp = tempfile::tempdir().unwrap();
        let dir = dir_tmp.path().to_path_buf();
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("study_runs.csv");
        let first = Attempt {
            run: "0-s1".into(),
            started_unix_s: 10,
            wall_s: 2.5,
            outcome: "interrupted".into(),
        };
        record_attempts(&path, std::slice::from_ref(&first)).unwrap();
        let second = Attempt {
            outcome: "finished".into(),
            ..first.clone()
        };
        record_attempts(&path, std::slice::from_ref(&second)).unwrap();
        assert_eq!(read_attempts(&path).unwrap(), vec![first, second]);
    }

    #[test]
    fn attempts_of_processes_that_end_together_keep_one_header_and_every_row() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("study_runs.csv");
        let writers: Vec<_> = (0..8)
            .map(|i| {
                let path = path.clone();
                std::thread::spawn(move || {
                    let attempt = Attempt {
                        run: format!("safe-50-s{i}"),
                        started_unix_s: i,
                        wall_s: 1.0,
                        outcome: "finished".into(),
                    };
                    record_attempts(&path, &vec![attempt; 50]).unwrap();
                })
            })
            .collect();
        for writer in writers {
            writer.join().unwrap();
        }
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.matches("run,started_unix_s").count(), 1, "{text}");
        assert_eq!(read_attempts(&path).unwrap().len(), 8 * 50);
    }

    #[test]
    fn a_run_whose_demonstrations_a_running_sibling_collects_lets_another_start_first() {
        let runs = crate::study::plan::shipped_plan("finetune-study.toml");
        let launch = |name: &str| {
            let run = runs.iter().find(|r| r.name == name).unwrap().clone();
            Launch {
                demo_siblings: shared_demos::siblings(&run, &runs),
                run,
                resume: false,
                env_steps_done: 0,
                updates_done: 0,
            }
        };
        let study = tempfile::tempdir().unwrap();
        let queue: std::collections::VecDeque<Vec<Launch>> = [
            launch("actor_bc-50-s1"),
            launch("safe-50-s1"),
            launch("none-0-s1"),
        ]
        .into_iter()
        .map(|l| vec![l])
        .collect();
        assert_eq!(next_ready(&queue, &[], study.path()), Some(0));
        assert_eq!(
            next_ready(&queue, &["paper-50-s1"], study.path()),
            Some(2),
            "the two arms wait for paper's demonstrations; none needs none"
        );
        assert_eq!(
            next_ready(
                &queue.range(..2).cloned().collect(),
                &["paper-50-s1"],
                study.path()
            ),
            None
        );
        let mut resumed = launch("safe-50-s1");
        resumed.resume = true;
        assert_eq!(
            next_ready(
                &[vec![resumed]].into_iter().collect(),
                &["paper-50-s1"],
                study.path()
            ),
            Some(0),
            "a resumed run has its own demonstrations"
        );
    }
}
