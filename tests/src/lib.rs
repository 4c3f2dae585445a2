//! Helpers for the cross-process tests: find the workspace's built binaries and run them as child
//! processes on loopback, stopping them when the test ends.
//!
//! The binaries are built by `scripts/test.sh` (`cargo build --release --bins`) before the tests run,
//! with the same profile as the tests.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// Path of a workspace binary built with the same profile as the running test.
pub fn workspace_binary(name: &str) -> PathBuf {
    // A test executable lives in target/<profile>/deps/; binaries in target/<profile>/.
    let exe = std::env::current_exe().expect("test executable path");
    let profile_dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("target/<profile> folder");
    let path = profile_dir.join(name);
    assert!(
        path.exists(),
        "{} is not built; run `cargo build --bins` with this test's profile first (scripts/test.sh does)",
        path.display()
    );
    path
}

/// A learner child process serving on a free loopback port; killed when dropped.
pub struct LearnerProcess {
    child: Child,
    /// The address it listens on.
    pub addr: SocketAddr,
}

impl LearnerProcess {
    /// Starts `learner serve` on 127.0.0.1 port 0 and waits for its "listening on" line.
    pub fn start() -> Self {
        let mut child = Command::new(workspace_binary("learner"))
            .args(["serve", "--listen", "127.0.0.1:0"])
            .env_remove("LD_LIBRARY_PATH")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn learner");
        let stdout = child.stdout.take().expect("learner stdout");
        let mut lines = BufReader::new(stdout).lines();
        let addr = loop {
            let line = lines
                .next()
                .expect("learner exited before listening")
                .expect("read learner stdout");
            if let Some(addr) = line.strip_prefix("listening on ") {
                break addr.trim().parse().expect("bound address");
            }
        };
        // Keep draining stdout so that the learner never writes into a closed pipe.
        std::thread::spawn(move || lines.for_each(drop));
        Self { child, addr }
    }

    /// The endpoint URL for a tonic client.
    pub fn endpoint(&self) -> String {
        format!("http://{}", self.addr)
    }

    /// Sends SIGTERM and waits up to `limit` for the process to exit; returns its exit status.
    pub fn terminate(mut self, limit: Duration) -> Option<std::process::ExitStatus> {
        let pid = self.child.id().to_string();
        Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .expect("send SIGTERM");
        let deadline = std::time::Instant::now() + limit;
        while std::time::Instant::now() < deadline {
            if let Some(status) = self.child.try_wait().expect("wait for learner") {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }
}

impl Drop for LearnerProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
