//! Local mode: the learner starts `N` actor processes on loopback itself (`--local-actors N`), so a
//! whole run needs one command on one machine. The `actor` binary is the one built beside the
//! `learner` binary.
//!
//! Stopping them: [`LocalActors::terminate`] asks every child that is still running to stop
//! (SIGTERM: each abandons its episode and exits within seconds), [`LocalActors::stop`] then waits
//! for them and kills what is left after the grace period. A child is never signalled after it has
//! been reaped, so its process id cannot name another process; the children are also killed if
//! the handle is dropped without [`LocalActors::stop`].
//!
//! A learner that dies without a chance to stop them (`kill -9`, an OOM kill, a node failure)
//! takes them along: each child asks the kernel for SIGTERM when its parent ends
//! ([`common::shutdown::terminate_with_parent`], set between fork and exec). Remote actors are
//! not children and keep reconnecting, as they should.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

use anyhow::Context;
use common::shutdown::{send_signal, Signal};
use tokio::process::{Child, Command};

/// The spawned actor processes.
pub struct LocalActors {
    children: Vec<Child>,
}

/// The `actor` binary next to the running executable.
pub fn actor_binary() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the learner binary")?;
    let path = exe.with_file_name("actor");
    anyhow::ensure!(
        path.is_file(),
        "local mode needs the actor binary at {} (build it: cargo build --release --bins)",
        path.display()
    );
    Ok(path)
}

impl LocalActors {
    /// Starts `count` actors, each stepping `envs` environments, connected to `learner`, sharing
    /// the turbulence-box cache `box_cache`. Must be called inside the tokio runtime.
    pub fn spawn(
        count: usize,
        envs: usize,
        learner: SocketAddr,
        box_cache: &Path,
    ) -> anyhow::Result<Self> {
        let binary = actor_binary()?;
        let parent = std::process::id();
        let mut children = Vec::with_capacity(count);
        for index in 0..count {
            let mut command = Command::new(&binary);
            // SAFETY: the hook runs in the forked child before exec and makes only
            // async-signal-safe calls (prctl, getppid).
            unsafe {
                command.pre_exec(move || common::shutdown::terminate_with_parent(parent));
            }
            let child = command
                .args(["work", "--learner", &format!("http://{learner}")])
                .args([
                    "--envs",
                    &envs.to_string(),
                    "--name",
                    &format!("local-{index}"),
                ])
                .arg("--box-cache")
                .arg(box_cache)
                .stdin(Stdio::null())
                .kill_on_drop(true)
                .spawn()
                .with_context(|| format!("starting {}", binary.display()))?;
            children.push(child);
        }
        tracing::info!(count, envs, "local actors started");
        Ok(Self { children })
    }

    /// Asks every actor that is still running to stop (SIGTERM).
    pub fn terminate(&self) {
        for child in &self.children {
            // `id()` is `None` once the child has been reaped.
            if let Some(pid) = child.id() {
                if let Err(error) = send_signal(pid, Signal::Terminate) {
                    tracing::warn!(pid, %error, "could not signal a local actor");
                }
            }
        }
    }

    /// Waits up to `limit` for every actor to exit; returns whether they all did.
    pub async fn wait(&mut self, limit: Duration) -> bool {
        let all = wait_all(&mut self.children);
        tokio::time::timeout(limit, all).await.is_ok()
    }

    /// Stops every actor: SIGTERM, up to `grace` to exit, then SIGKILL for the rest.
    pub async fn stop(mut self, grace: Duration) {
        self.terminate();
        if !self.wait(grace).await {
            tracing::warn!(
                grace_s = grace.as_secs_f64(),
                "local actors still running after SIGTERM; killing them"
            );
            for child in &mut self.children {
                let _ = child.start_kill();
            }
            wait_all(&mut self.children).await;
        }
    }
}

/// Waits for each child in turn (their exits overlap; the total is the slowest one).
async fn wait_all(children: &mut [Child]) {
    for child in children {
        if let Err(error) = child.wait().await {
            tracing::warn!(%error, "waiting for a local actor");
        }
    }
}
