//! The cluster files pass their checks without a cluster:
//!
//! * the Kubernetes manifests of `deploy/k8s/` and those `learner study --emit k8s` writes are
//!   valid against the Kubernetes schemas (`kubernetes-validate --strict`, installed from PyPI by
//!   `scripts/test.sh`), a broken manifest is caught, and all of them name the images
//!   `deploy/build-images.sh` builds;
//! * the Slurm scripts (`deploy/slurm/`, and those `--emit slurm` writes) and the deploy shell
//!   scripts parse (`bash -n`) and pass `shellcheck` (from Debian, installed by `scripts/test.sh`
//!   where apt-get can; said loudly when missing).

use std::path::{Path, PathBuf};
use std::process::Command;

use integration_tests::python::repo_root;
use integration_tests::{scratch_dir, test_config, workspace_binary};

/// `learner study --config tests/configs/tiny-study.toml --emit KIND OUT EXTRA…`.
fn emit(kind: &str, out: &Path, extra: &[&str]) {
    let status = Command::new(workspace_binary("learner"))
        .args(["study", "--config"])
        .arg(test_config("tiny-study"))
        .args(["--emit", kind])
        .arg(out)
        .args(extra)
        .stdout(std::process::Stdio::null())
        .status()
        .expect("learner study --emit");
    assert!(status.success(), "--emit {kind}");
}

/// The files in `dir` ending in `suffix`, sorted.
fn files(dir: &Path, suffix: &str) -> Vec<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("entry").path())
        .filter(|p| p.to_string_lossy().ends_with(suffix))
        .collect();
    found.sort();
    found
}

/// `kubernetes-validate --strict FILES`: whether all passed, and its report.
fn validate(manifests: &[PathBuf]) -> (bool, String) {
    let validator = repo_root().join(".venv/bin/kubernetes-validate");
    assert!(
        validator.exists(),
        "{} is missing: scripts/test.sh installs it (pip, pinned)",
        validator.display()
    );
    let output = Command::new(validator)
        .arg("--strict")
        .args(manifests)
        .output()
        .expect("run kubernetes-validate");
    let report = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    (output.status.success(), report)
}

#[test]
fn kubernetes_manifests_validate_against_the_schemas() {
    let scratch = scratch_dir("k8s-validate");
    let k8s = repo_root().join("deploy/k8s");
    let mut manifests = files(&k8s, ".yaml");
    manifests.extend(files(&k8s.join("secret-template"), ".yaml"));
    for (folder, extra) in [("local", vec![]), ("pool", vec!["--remote-actors", "3"])] {
        let out = scratch.join(folder);
        emit("k8s", &out, &extra);
        manifests.extend(files(&out, ".yaml"));
    }
    let (passed, report) = validate(&manifests);
    assert!(passed, "the manifests are valid:\n{report}");
    assert_eq!(
        report.matches(" passed ").count(),
        // deploy/k8s: Service + StatefulSet, Deployment, 2 Secrets; emitted: ConfigMap, PVC,
        // 4 Jobs + report Job, and 4 Services + 4 Deployments with remote actors.
        5 + 7 + 15,
        "every object was checked:\n{report}"
    );

    // The learner and actor images everywhere are the ones deploy/build-images.sh builds.
    let text = |p: &PathBuf| std::fs::read_to_string(p).expect("manifest");
    for manifest in &manifests {
        let body = text(manifest);
        for line in body
            .lines()
            .filter(|l| l.trim_start().starts_with("image:"))
        {
            assert!(
                line.contains("windfarm-learner:latest") || line.contains("windfarm-actor:latest"),
                "{}: {line}",
                manifest.display()
            );
        }
    }
    let compose = std::fs::read_to_string(repo_root().join("deploy/compose.yaml")).unwrap();
    assert!(
        compose.contains("image: windfarm-learner:") && compose.contains("image: windfarm-actor:")
    );

    // A broken manifest is caught: the check is real.
    let broken = scratch.join("broken.yaml");
    std::fs::write(
        &broken,
        text(&k8s.join("actors.yaml")).replace("replicas: 4", "replicas: four"),
    )
    .unwrap();
    let (passed, report) = validate(&[broken]);
    assert!(!passed, "a string replica count is refused:\n{report}");
}

/// Whether `shellcheck` is on the PATH.
fn shellcheck_available() -> bool {
    Command::new("shellcheck")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn slurm_and_deploy_scripts_parse_and_pass_shellcheck() {
    let scratch = scratch_dir("slurm-check");
    let emitted = scratch.join("slurm");
    emit("slurm", &emitted, &["--local-actors", "2"]);
    let deploy = repo_root().join("deploy");
    let mut scripts = files(&deploy.join("slurm"), ".sbatch");
    scripts.extend(files(&deploy.join("slurm"), ".sh"));
    scripts.extend(files(&deploy, ".sh"));
    scripts.extend(files(&emitted, ".sbatch"));
    assert_eq!(scripts.len(), 6, "{scripts:?}");
    for script in &scripts {
        let output = Command::new("bash").arg("-n").arg(script).output().unwrap();
        assert!(
            output.status.success(),
            "{} does not parse: {}",
            script.display(),
            String::from_utf8_lossy(&output.stderr)
        );
    }
    if !shellcheck_available() {
        eprintln!("\n=== SKIPPED: shellcheck is not installed (scripts/test.sh installs it with apt-get); bash -n passed ===\n");
        return;
    }
    let output = Command::new("shellcheck")
        .args(["-x", "--severity=style"])
        .args(&scripts)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "shellcheck:\n{}",
        String::from_utf8_lossy(&output.stdout)
    );
}
