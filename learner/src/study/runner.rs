//! Runs a study's launches, K at a time, and shows the study's progress and ETA. A launch is one
//! run, or with `--population` a group of runs that one child trains as a population
//! (`learner train --population`, [`crate::study::groups`]); its log is then the first run's.
//!
//! Each launch is one `learner train` child process (`runner/child.rs`: starting it, its log, its
//! progress). A fresh run whose demonstrations a running sibling still collects, or whose branch
//! parent has no checkpoint yet, waits in the queue while others start. Every attempt is recorded
//! in `study_runs.csv` ([`crate::study::attempts`]) as it ends.

mod child;

use std::path::Path;
use std::time::{Duration, Instant};

use common::shutdown::{send_signal, Signal};

use crate::study::attempts::{record_attempts, Attempt};
use crate::study::plan::PlannedRun;
use crate::study::shared_demos;
pub use child::ChildOptions;
use child::{group_name, Running};

/// Seconds between progress lines.
const PROGRESS_EVERY: Duration = Duration::from_secs(10);

/// Seconds between looks at a running sibling's demonstrations while every queued run waits for
/// them.
const WAIT_FOR_DEMOS_POLL: Duration = Duration::from_secs(5);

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

#[cfg(test)]
mod tests {
    use super::*;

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
