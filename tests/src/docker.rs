//! Real containers for the deployment tests: whether a Docker Engine answers, the compose tool
//! (`docker compose` or `docker-compose`), the project's images (built once per test process by
//! `deploy/build-images.sh`, the script users run), and compose projects that are taken down with
//! their volumes when dropped, also when a test fails.
//!
//! Every command runs under `timeout`, so no test waits on a stuck Engine for ever. Compose tests
//! take [`exclusive`] first: on 2 cores one project at a time is all that runs well.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub use crate::run_bounded;
use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

use crate::python::repo_root;

/// The image tag the tests build and run (users' `latest` stays untouched).
pub const TEST_TAG: &str = "test";

/// `docker args`, bounded by two minutes.
pub fn docker(args: &[&str]) -> Output {
    run_bounded("docker", args, &[], Duration::from_secs(120))
}

/// Its stdout as text, trimmed; panics with stderr when the command failed.
pub fn stdout_of(output: &Output, what: &str) -> String {
    assert!(
        output.status.success(),
        "{what} failed ({}): {}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).trim().to_string()
}

/// Whether a Docker Engine answers (`docker info`); when none does, prints a loud `SKIPPED` line
/// naming `test`, so that a skipped container test is never mistaken for a passed one. In CI
/// (`CI=true`), where the machine starts an engine before the suite, a missing engine fails the
/// test instead: a green CI must mean the containers ran.
///
/// # Panics
/// With `CI=true` and no engine answering.
pub fn engine_or_skip(test: &str) -> bool {
    static ANSWERS: OnceLock<bool> = OnceLock::new();
    let answers = *ANSWERS.get_or_init(|| {
        Command::new("timeout")
            .args(["20", "docker", "info"])
            .output()
            .is_ok_and(|o| o.status.success())
    });
    if !answers {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but no Docker Engine answers `docker info`: {test} cannot run"
        );
        eprintln!("\n=== SKIPPED: no Docker Engine: {test} did not run ===\n");
        println!("SKIPPED: no Docker Engine ({test})");
    }
    answers
}

/// Holds the one-compose-project-at-a-time lock (a failed test does not poison it for the others).
pub fn exclusive() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// The compose tool: the `docker compose` plugin where present, else `docker-compose`.
fn compose_tool() -> &'static [&'static str] {
    static TOOL: OnceLock<Vec<&'static str>> = OnceLock::new();
    TOOL.get_or_init(|| {
        let plugin = Command::new("timeout")
            .args(["20", "docker", "compose", "version"])
            .output()
            .is_ok_and(|o| o.status.success());
        if plugin {
            vec!["docker", "compose"]
        } else {
            vec!["docker-compose"]
        }
    })
}

/// Builds the images with `deploy/build-images.sh` under [`TEST_TAG`], once per test process
/// (the base image and unchanged layers are reused, so a rebuild takes seconds).
pub fn images() {
    static BUILT: OnceLock<Result<(), String>> = OnceLock::new();
    let built = BUILT.get_or_init(|| {
        let script = repo_root().join("deploy/build-images.sh");
        let output = run_bounded(
            "bash",
            &[script.to_str().expect("UTF-8 path")],
            &[("WINDFARM_IMAGE_TAG", TEST_TAG)],
            Duration::from_secs(900),
        );
        if output.status.success() {
            Ok(())
        } else {
            Err(format!(
                "deploy/build-images.sh failed ({}): {}",
                output.status,
                String::from_utf8_lossy(&output.stderr)
            ))
        }
    });
    if let Err(error) = built {
        panic!("{error}");
    }
}

/// A compose project of its own name (`deploy/compose.yaml` plus override files), with the test
/// images and fresh secrets; `down -v` when dropped.
pub struct ComposeProject {
    /// The project name (unique per test and process).
    pub name: String,
    files: Vec<PathBuf>,
    env: Vec<(String, String)>,
}

impl ComposeProject {
    /// A project named after `test` on `deploy/compose.yaml` and `overrides`, its secrets made by
    /// `deploy/make-secrets.sh` into `secrets` (a folder of the test), metrics published on
    /// `metrics_port` of 127.0.0.1.
    pub fn new(test: &str, overrides: &[&Path], secrets: &Path, metrics_port: u16) -> Self {
        let script = repo_root().join("deploy/make-secrets.sh");
        let made = run_bounded(
            "bash",
            &[
                script.to_str().expect("UTF-8"),
                secrets.to_str().expect("UTF-8"),
            ],
            &[],
            Duration::from_secs(60),
        );
        stdout_of(&made, "deploy/make-secrets.sh");
        let mut files = vec![repo_root().join("deploy/compose.yaml")];
        files.extend(overrides.iter().map(|p| p.to_path_buf()));
        let name: String = format!("wft{}{test}", std::process::id())
            .chars()
            .filter(char::is_ascii_alphanumeric)
            .collect::<String>()
            .to_lowercase();
        Self {
            name,
            files,
            env: vec![
                ("WINDFARM_IMAGE_TAG".into(), TEST_TAG.into()),
                ("WINDFARM_SECRETS".into(), secrets.display().to_string()),
                ("WINDFARM_METRICS_PORT".into(), metrics_port.to_string()),
            ],
        }
    }

    /// `compose -p NAME -f … args`, bounded by `limit`.
    pub fn compose(&self, args: &[&str], limit: Duration) -> Output {
        let tool = compose_tool();
        let mut all: Vec<&str> = tool[1..].to_vec();
        all.extend(["-p", &self.name]);
        for file in &self.files {
            all.extend(["-f", file.to_str().expect("UTF-8 path")]);
        }
        all.extend_from_slice(args);
        let envs: Vec<(&str, &str)> = self
            .env
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        run_bounded(tool[0], &all, &envs, limit)
    }

    /// `compose up -d` with `scale` actors.
    pub fn up(&self, actors: usize) {
        let scale = format!("actor={actors}");
        let output = self.compose(&["up", "-d", "--scale", &scale], Duration::from_secs(180));
        stdout_of(&output, "compose up");
    }

    /// The container ids of `service`, in a stable order.
    pub fn containers(&self, service: &str) -> Vec<String> {
        let output = self.compose(&["ps", "-q", service], Duration::from_secs(60));
        let mut ids: Vec<String> = stdout_of(&output, "compose ps")
            .lines()
            .map(str::to_string)
            .collect();
        ids.sort();
        ids
    }

    /// The one learner container.
    pub fn learner(&self) -> String {
        let ids = self.containers("learner");
        assert_eq!(ids.len(), 1, "one learner container");
        ids[0].clone()
    }

    /// The project's network (`<project>_default`).
    pub fn network(&self) -> String {
        format!("{}_default", self.name)
    }
}

impl Drop for ComposeProject {
    fn drop(&mut self) {
        let down = self.compose(
            &["down", "-v", "--remove-orphans", "-t", "5"],
            Duration::from_secs(120),
        );
        if !down.status.success() {
            eprintln!(
                "compose down of {} failed: {}",
                self.name,
                String::from_utf8_lossy(&down.stderr)
            );
        }
    }
}

/// A container's logs (stdout and stderr together), without terminal colour codes.
pub fn logs(container: &str) -> String {
    let output = docker(&["logs", container]);
    let mut text = String::from_utf8_lossy(&output.stdout).into_owned();
    text.push_str(&String::from_utf8_lossy(&output.stderr));
    without_colours(&text)
}

/// `text` without ANSI escape sequences (`ESC [ … letter`).
fn without_colours(text: &str) -> String {
    let mut plain = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for next in chars.by_ref() {
                if next.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            plain.push(c);
        }
    }
    plain
}

/// `running` or `exited` and the exit code, as `docker inspect` sees the container.
pub fn state(container: &str) -> (String, i64) {
    let output = docker(&[
        "inspect",
        "-f",
        "{{.State.Status}} {{.State.ExitCode}}",
        container,
    ]);
    let text = stdout_of(&output, "docker inspect");
    let (status, code) = text.split_once(' ').expect("status and exit code");
    (status.to_string(), code.parse().expect("exit code"))
}

/// Waits up to `limit` until `container` has exited; its exit code.
pub fn wait_exited(container: &str, limit: Duration) -> Option<i64> {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        let (status, code) = state(container);
        if status == "exited" || status == "dead" {
            return Some(code);
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    None
}

/// Waits up to `limit` until the logs of `container` hold a line containing `text`; that line.
pub fn wait_for_log(container: &str, text: &str, limit: Duration) -> Option<String> {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        if let Some(line) = logs(container).lines().find(|l| l.contains(text)) {
            return Some(line.to_string());
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    None
}

/// Copies `path` out of `container` (running or stopped) into `into`.
pub fn copy_out(container: &str, path: &str, into: &Path) {
    let from = format!("{container}:{path}");
    let output = docker(&["cp", &from, into.to_str().expect("UTF-8 path")]);
    stdout_of(&output, "docker cp");
}
