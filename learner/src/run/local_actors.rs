//! Local mode: the learner starts `N` actor processes on loopback itself (`--local-actors N`), so a
//! whole run needs one command on one machine. The `actor` binary is the one built beside the
//! `learner` binary. The children are stopped (SIGTERM, then killed) when this handle is dropped.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;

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
    /// the turbulence-box cache `box_cache`.
    pub fn spawn(
        count: usize,
        envs: usize,
        learner: SocketAddr,
        box_cache: &Path,
    ) -> anyhow::Result<Self> {
        let binary = actor_binary()?;
        let mut children = Vec::with_capacity(count);
        for index in 0..count {
            let child = Command::new(&binary)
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
                .spawn()
                .with_context(|| format!("starting {}", binary.display()))?;
            children.push(child);
        }
        tracing::info!(count, envs, "local actors started");
        Ok(Self { children })
    }

    /// Waits up to `limit` for every actor to exit by itself (they stop when the run finishes).
    pub fn wait(&mut self, limit: Duration) {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            let mut running = 0;
            for child in &mut self.children {
                if matches!(child.try_wait(), Ok(None)) {
                    running += 1;
                }
            }
            if running == 0 {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for LocalActors {
    fn drop(&mut self) {
        for child in &mut self.children {
            if matches!(child.try_wait(), Ok(None)) {
                let _ = Command::new("kill")
                    .args(["-TERM", &child.id().to_string()])
                    .status();
            }
        }
        self.wait(Duration::from_secs(5));
        for child in &mut self.children {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}
