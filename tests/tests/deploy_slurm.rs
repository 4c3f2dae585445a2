//! `deploy/slurm/train.sbatch` for real, on a one-node Slurm cluster of this test's own (Debian's
//! `slurm-wlm`: munged, slurmctld and slurmd in the foreground with a private key, socket, ports
//! and state folder, stopped when the test ends): `sbatch --wait` runs the tiny config to its end
//! with exact counts. On one node the script lets the learner run the actors itself. Skipped,
//! loudly, where Slurm is not installed (`scripts/test.sh` installs it where apt-get can) or the
//! daemons do not start as this user; `deploy_manifests.rs` still checks the script with `bash
//! -n` and shellcheck.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::demos::DemoSet;
use integration_tests::metrics::free_port;
use integration_tests::python::repo_root;
use integration_tests::{finished_fields, run_bounded, scratch_dir, test_config, workspace_binary};

/// The daemons of the private cluster; killed when dropped.
struct Daemons(Vec<Child>);

impl Drop for Daemons {
    fn drop(&mut self) {
        for child in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn installed(program: &str) -> bool {
    Path::new("/usr/sbin").join(program).exists() || Path::new("/usr/bin").join(program).exists()
}

fn skip(reason: &str) {
    eprintln!("\n=== SKIPPED: {reason}: the real Slurm run did not happen ===\n");
}

/// Starts munged, slurmctld and slurmd for one node (this host, 2 CPUs) under `dir`; the
/// `slurm.conf` path and the daemons, or `None` when they do not come up.
fn start_cluster(dir: &Path) -> Option<(std::path::PathBuf, Daemons)> {
    let host = String::from_utf8(Command::new("hostname").arg("-s").output().ok()?.stdout).ok()?;
    let host = host.trim();
    let key = dir.join("munge.key");
    std::fs::write(&key, [7u8; 1024]).ok()?;
    std::fs::set_permissions(&key, std::os::unix::fs::PermissionsExt::from_mode(0o400)).ok()?;
    let socket = dir.join("munge.socket");
    let path = |p: &str| dir.join(p).display().to_string();
    let conf = dir.join("slurm.conf");
    let text = format!(
        "ClusterName=windfarm-test\nSlurmctldHost={host}\nAuthType=auth/munge\nAuthInfo=socket={socket}\n\
         ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSchedulerType=sched/builtin\n\
         SelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\nSlurmUser=root\nSlurmdUser=root\n\
         StateSaveLocation={state}\nSlurmdSpoolDir={spool}\nSlurmctldPidFile={ctld_pid}\nSlurmdPidFile={d_pid}\n\
         SlurmctldLogFile={ctld_log}\nSlurmdLogFile={d_log}\nSlurmctldPort={ctld_port}\nSlurmdPort={d_port}\n\
         ReturnToService=2\nMpiDefault=none\nJobAcctGatherType=jobacct_gather/none\n\
         NodeName={host} CPUs=2 State=UNKNOWN\nPartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
        socket = socket.display(),
        state = path("state"),
        spool = path("spool"),
        ctld_pid = path("slurmctld.pid"),
        d_pid = path("slurmd.pid"),
        ctld_log = path("slurmctld.log"),
        d_log = path("slurmd.log"),
        ctld_port = free_port(),
        d_port = free_port(),
    );
    std::fs::write(&conf, text).ok()?;
    for sub in ["state", "spool"] {
        std::fs::create_dir_all(dir.join(sub)).ok()?;
    }
    let spawn = |program: &str, args: &[&str]| {
        Command::new(program)
            .args(args)
            .env("SLURM_CONF", &conf)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .ok()
    };
    let mut daemons = Daemons(Vec::new());
    let munge_args = [
        "-F".to_string(),
        "--force".into(),
        format!("--socket={}", socket.display()),
        format!("--key-file={}", key.display()),
        format!("--pid-file={}", path("munged.pid")),
        format!("--log-file={}", path("munged.log")),
        format!("--seed-file={}", path("munged.seed")),
    ];
    let munge_args: Vec<&str> = munge_args.iter().map(String::as_str).collect();
    daemons.0.push(spawn("munged", &munge_args)?);
    std::thread::sleep(Duration::from_millis(500));
    let conf_arg = conf.to_str()?;
    daemons.0.push(spawn("slurmctld", &["-D", "-f", conf_arg])?);
    std::thread::sleep(Duration::from_secs(1));
    daemons.0.push(spawn("slurmd", &["-D", "-f", conf_arg])?);
    // Up once the node is idle.
    let deadline = Instant::now() + Duration::from_secs(30);
    while Instant::now() < deadline {
        let output = Command::new("sinfo")
            .args(["-h", "-o", "%t"])
            .env("SLURM_CONF", &conf)
            .output()
            .ok()?;
        if String::from_utf8_lossy(&output.stdout).trim() == "idle" {
            return Some((conf, daemons));
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    None
}

#[test]
fn train_sbatch_runs_a_training_run_on_a_one_node_slurm() {
    if !["munged", "slurmctld", "slurmd", "sbatch", "sinfo"]
        .iter()
        .all(|p| installed(p))
    {
        skip("Slurm (slurm-wlm) is not installed");
        return;
    }
    let scratch = scratch_dir("slurm-run");
    let Some((conf, _daemons)) = start_cluster(&scratch) else {
        skip("the one-node Slurm cluster did not start");
        return;
    };
    let bin = workspace_binary("learner");
    let bin_dir = bin.parent().expect("binary folder").display().to_string();
    let config = test_config("tiny").display().to_string();
    let script = repo_root().join("deploy/slurm/train.sbatch");
    let job_dir = scratch.join("job");
    std::fs::create_dir_all(&job_dir).unwrap();
    let chdir = format!("--chdir={}", job_dir.display());
    let output = run_bounded(
        "sbatch",
        &[
            "--wait",
            "--nodes=1",
            "--cpus-per-task=2",
            &chdir,
            script.to_str().unwrap(),
        ],
        &[
            ("SLURM_CONF", conf.to_str().unwrap()),
            ("WINDFARM_BIN", &bin_dir),
            ("WINDFARM_CONFIG", &config),
        ],
        Duration::from_secs(300),
    );
    let log = std::fs::read_dir(&job_dir)
        .unwrap()
        .flatten()
        .find(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with("slurm-windfarm-train-")
        })
        .map(|e| std::fs::read_to_string(e.path()).unwrap())
        .unwrap_or_default();
    assert!(
        output.status.success(),
        "sbatch --wait: {}\n{log}",
        String::from_utf8_lossy(&output.stderr)
    );
    let line = log
        .lines()
        .find(|l| l.starts_with("run finished:"))
        .unwrap_or_else(|| panic!("no `run finished:` in the job's output:\n{log}"));
    let fields = finished_fields(line);
    let demos = DemoSet::read(&job_dir.join("runs/tiny/demos/demos.bin")).expect("demonstrations");
    assert_eq!(
        fields["transitions"],
        demos.steps() as u64 + fields["env_steps"],
        "transitions = demonstration steps + online steps"
    );
}
