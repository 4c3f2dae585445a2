//! Python child processes for the tests of the `windfarm_gym` package and the example client: the
//! repository's `.venv` interpreter, the package installed once per test binary with pip (as a
//! user would), and a child that is killed if the test ends first.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The repository root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the repository")
        .to_path_buf()
}

/// The `.venv` interpreter (`scripts/test.sh` installs the packages the tests need).
pub fn venv_python() -> PathBuf {
    let python = repo_root().join(".venv/bin/python");
    assert!(
        python.exists(),
        "{} is missing; run scripts/test.sh (it sets up .venv with the Python packages)",
        python.display()
    );
    python
}

/// A folder holding `windfarm_gym` installed by `pip install --target` (once per test process), to
/// put on `PYTHONPATH`. pip builds from a copy of `python/` and `proto/` in the temp folder, so
/// that its build folders never land in the checkout and parallel test binaries do not race.
pub fn installed_package() -> &'static Path {
    static SITE: OnceLock<PathBuf> = OnceLock::new();
    SITE.get_or_init(|| {
        let scratch = std::env::temp_dir().join(format!("windfarm-gym-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&scratch);
        let (source, site) = (scratch.join("src"), scratch.join("site"));
        for folder in ["python", "proto"] {
            copy_tree(&repo_root().join(folder), &source.join(folder));
        }
        let status = Command::new(venv_python())
            .args([
                "-m",
                "pip",
                "install",
                "-q",
                "--disable-pip-version-check",
                "--no-deps",
            ])
            .args(["--no-build-isolation", "--no-compile", "--target"])
            .arg(&site)
            .arg(source.join("python"))
            .status()
            .expect("run pip");
        assert!(status.success(), "pip install ./python failed: {status}");
        site
    })
}

/// Copies the files below `from` to `to`, leaving out Python's caches and build folders.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("create copy folder");
    for entry in std::fs::read_dir(from)
        .expect("read source folder")
        .flatten()
    {
        let name = entry.file_name();
        let name_text = name.to_string_lossy();
        if name_text == "__pycache__" || name_text == "build" || name_text.ends_with(".egg-info") {
            continue;
        }
        let path = entry.path();
        if path.is_dir() {
            copy_tree(&path, &to.join(&name));
        } else {
            std::fs::copy(&path, to.join(&name)).expect("copy source file");
        }
    }
}

/// The library folders of the NVIDIA runtime wheels that `scripts/test.sh` installs beside the
/// lean CPU libtorch, so that Python's `import torch` loads (for `LD_LIBRARY_PATH`); empty on the
/// CUDA set-up, whose torch finds its own.
pub fn torch_runtime_library_path() -> String {
    let root = repo_root().join(".venv/torch-cuda-libs/nvidia");
    let Ok(entries) = std::fs::read_dir(&root) else {
        return String::new();
    };
    let mut dirs: Vec<String> = entries
        .flatten()
        .map(|entry| entry.path().join("lib"))
        .filter(|lib| lib.is_dir())
        .map(|lib| lib.display().to_string())
        .collect();
    dirs.sort();
    dirs.join(":")
}

/// A Python child process with captured output; killed if dropped before it exits.
pub struct PythonProcess {
    child: Child,
    output: [Option<std::thread::JoinHandle<String>>; 2],
}

/// How a [`PythonProcess`] ended.
#[derive(Debug)]
pub struct PythonExit {
    /// Its exit status.
    pub status: ExitStatus,
    /// Everything it wrote to stdout.
    pub stdout: String,
    /// Everything it wrote to stderr.
    pub stderr: String,
}

impl PythonProcess {
    /// Runs the `.venv` interpreter with `args` in `cwd` and extra environment variables.
    pub fn start(args: &[&str], cwd: &Path, envs: &[(&str, &str)]) -> Self {
        let mut child = Command::new(venv_python())
            .args(args)
            .current_dir(cwd)
            .envs(envs.iter().copied())
            .env("PYTHONUNBUFFERED", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn python");
        let drain = |mut pipe: Box<dyn Read + Send>| {
            std::thread::spawn(move || {
                let mut text = String::new();
                let _ = pipe.read_to_string(&mut text);
                text
            })
        };
        let stdout = drain(Box::new(child.stdout.take().expect("stdout")));
        let stderr = drain(Box::new(child.stderr.take().expect("stderr")));
        Self {
            child,
            output: [Some(stdout), Some(stderr)],
        }
    }

    /// Waits up to `limit` for it to exit; panics (killing it) after that.
    pub fn wait(mut self, limit: Duration) -> PythonExit {
        let deadline = Instant::now() + limit;
        let status = loop {
            if let Some(status) = self.child.try_wait().expect("wait for python") {
                break status;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                let _ = self.child.wait();
                let [out, err] = self.take_output();
                panic!("python did not finish within {limit:?}\nstdout:\n{out}\nstderr:\n{err}");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let [stdout, stderr] = self.take_output();
        PythonExit {
            status,
            stdout,
            stderr,
        }
    }

    fn take_output(&mut self) -> [String; 2] {
        self.output.each_mut().map(|h| {
            h.take()
                .map(|h| h.join().unwrap_or_default())
                .unwrap_or_default()
        })
    }
}

impl Drop for PythonProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
