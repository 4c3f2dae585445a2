//! `learner study --emit slurm DIR` / `--emit k8s DIR`: the same study as cluster jobs, one run
//! per job. Every job runs `learner study --config study.toml --run INDEX`, which does what the
//! local study does for that one run (skip it if finished, resume it if interrupted), so a
//! re-submitted job never redoes work; `learner report runs/<name>` then draws the report from the
//! shared `runs/` folder.
//!
//! * Slurm: `study.sbatch` (a job array, one task per run, each with its local actors on its
//!   allocation's cores), `report.sbatch`, `runs.txt` (index → run) and `study.toml`.
//! * Kubernetes: a ConfigMap with `study.toml`, a PersistentVolumeClaim for `runs/`, one Job per
//!   run (with local actors in its pod, or, with `--remote-actors R`, a Service and a Deployment of
//!   `R` actor pods per run) and a report Job. Strings are written as JSON-quoted YAML scalars.

use std::path::Path;

use anyhow::Context;

use crate::study::file::StudyFile;
use crate::study::plan::PlannedRun;

/// What the emitted jobs run with.
#[derive(Debug, Clone)]
pub struct EmitOptions {
    /// Local actor processes per run (ignored with `remote_actors`).
    pub local_actors: usize,
    /// Kubernetes: actor pods per run in a Deployment instead of local actors.
    pub remote_actors: Option<usize>,
    /// Kubernetes: the learner image (`windfarm-learner`, with the `actor` binary for local
    /// actors).
    pub image: String,
    /// Kubernetes: the actor image (`windfarm-actor`) of the remote actor pods.
    pub actor_image: String,
}

/// The port a run's learner listens on inside a pod.
const POD_PORT: u16 = 50051;

/// A YAML double-quoted scalar (JSON string syntax is valid YAML).
fn q(text: &str) -> String {
    serde_json::to_string(text).expect("a string serialises")
}

/// A Kubernetes object name: lowercase letters, digits and `-`.
fn k8s_name(parts: &[&str]) -> String {
    let joined = parts.join("-").to_ascii_lowercase();
    let cleaned: String = joined
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    cleaned.trim_matches('-').chars().take(63).collect()
}

fn write(dir: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    let path = dir.join(name);
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
}

/// Writes the Slurm files into `dir`.
pub fn slurm(
    dir: &Path,
    config: &StudyFile,
    runs: &[PlannedRun],
    options: &EmitOptions,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write(dir, "study.toml", &config.to_toml_string())?;
    let listing: String = runs
        .iter()
        .enumerate()
        .map(|(i, r)| format!("{i} {}\n", r.name))
        .collect();
    write(dir, "runs.txt", &listing)?;
    let name = &config.base.name;
    let cpus = 1 + options.local_actors;
    let study_toml = dir.join("study.toml");
    let study_toml = study_toml.display().to_string();
    let array = format!(
        "#!/bin/bash\n\
         # One task per run of study `{name}` ({count} runs: see runs.txt). Submit from the folder\n\
         # that holds runs/ (the tasks share it): sbatch {dir}/study.sbatch\n\
         #SBATCH --job-name={name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --output=slurm-{name}-%A_%a.out\n\
         set -euo pipefail\n\
         cd \"${{SLURM_SUBMIT_DIR:-.}}\"\n\
         LEARNER=\"${{LEARNER:-target/release/learner}}\"\n\
         \"$LEARNER\" study --config {config} --run \"$SLURM_ARRAY_TASK_ID\" \\\n\
         \x20   --local-actors {actors} --runs-dir runs\n",
        count = runs.len(),
        dir = dir.display(),
        last = runs.len().saturating_sub(1),
        config = shell_quote(&study_toml),
        actors = options.local_actors,
    );
    write(dir, "study.sbatch", &array)?;
    let report = format!(
        "#!/bin/bash\n\
         # The report of study `{name}` once every task of study.sbatch has finished:\n\
         #   sbatch --dependency=afterok:<array job id> {dir}/report.sbatch\n\
         #SBATCH --job-name={name}-report\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --output=slurm-{name}-report-%j.out\n\
         set -euo pipefail\n\
         cd \"${{SLURM_SUBMIT_DIR:-.}}\"\n\
         LEARNER=\"${{LEARNER:-target/release/learner}}\"\n\
         \"$LEARNER\" report {runs}\n",
        dir = dir.display(),
        runs = shell_quote(&format!("runs/{name}")),
    );
    write(dir, "report.sbatch", &report)
}

/// `text` single-quoted for bash.
fn shell_quote(text: &str) -> String {
    format!("'{}'", text.replace('\'', r"'\''"))
}

/// Writes the Kubernetes manifests into `dir`.
pub fn kubernetes(
    dir: &Path,
    config: &StudyFile,
    runs: &[PlannedRun],
    options: &EmitOptions,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let study = k8s_name(&[&config.base.name]);
    let config_map = k8s_name(&[&study, "config"]);
    let claim = k8s_name(&[&study, "runs"]);
    let toml = config.to_toml_string();
    let indented: String = toml.lines().map(|l| format!("    {l}\n")).collect();
    write(
        dir,
        "configmap.yaml",
        &format!(
            "apiVersion: v1\nkind: ConfigMap\nmetadata:\n  name: {}\n  labels:\n    study: {}\ndata:\n  study.toml: |\n{indented}",
            q(&config_map),
            q(&study)
        ),
    )?;
    write(
        dir,
        "pvc.yaml",
        &format!(
            "apiVersion: v1\nkind: PersistentVolumeClaim\nmetadata:\n  name: {}\n  labels:\n    study: {}\nspec:\n  accessModes: [\"ReadWriteMany\"]\n  resources:\n    requests:\n      storage: \"50Gi\"\n",
            q(&claim),
            q(&study)
        ),
    )?;
    let local = if options.remote_actors.is_some() {
        0
    } else {
        options.local_actors
    };
    for (index, run) in runs.iter().enumerate() {
        let job = k8s_name(&[&study, &run.name]);
        let service = k8s_name(&[&job, "learner"]);
        let command = [
            "learner".to_string(),
            "study".into(),
            "--config".into(),
            "/config/study.toml".into(),
            "--run".into(),
            index.to_string(),
            "--local-actors".into(),
            local.to_string(),
            "--runs-dir".into(),
            "/runs".into(),
            "--listen".into(),
            format!("0.0.0.0:{POD_PORT}"),
        ];
        let command: Vec<String> = command.iter().map(|c| q(c)).collect();
        let manifest = pod_job(&PodJob {
            name: &job,
            study: &study,
            run: &run.name,
            image: &options.image,
            command: &command.join(", "),
            cpus: 1 + local,
            config_map: &config_map,
            claim: &claim,
        });
        write(dir, &format!("job-{index:02}-{}.yaml", run.name), &manifest)?;
        if let Some(replicas) = options.remote_actors {
            write(
                dir,
                &format!("service-{index:02}-{}.yaml", run.name),
                &format!(
                    "apiVersion: v1\nkind: Service\nmetadata:\n  name: {}\n  labels:\n    study: {}\nspec:\n  selector:\n    job-name: {}\n  ports:\n  - port: {POD_PORT}\n    targetPort: {POD_PORT}\n",
                    q(&service),
                    q(&study),
                    q(&job)
                ),
            )?;
            write(
                dir,
                &format!("actors-{index:02}-{}.yaml", run.name),
                &actor_deployment(&job, &study, &service, replicas, &options.actor_image),
            )?;
        }
    }
    let report = [
        "learner".to_string(),
        "report".into(),
        format!("/runs/{}", config.base.name),
    ];
    let report: Vec<String> = report.iter().map(|c| q(c)).collect();
    write(
        dir,
        "report-job.yaml",
        &pod_job(&PodJob {
            name: &k8s_name(&[&study, "report"]),
            study: &study,
            run: "report",
            image: &options.image,
            command: &report.join(", "),
            cpus: 1,
            config_map: &config_map,
            claim: &claim,
        }),
    )
}

/// The fields of one pod's Job.
struct PodJob<'a> {
    name: &'a str,
    study: &'a str,
    run: &'a str,
    image: &'a str,
    command: &'a str,
    cpus: usize,
    config_map: &'a str,
    claim: &'a str,
}

fn pod_job(j: &PodJob<'_>) -> String {
    format!(
        "apiVersion: batch/v1\nkind: Job\nmetadata:\n  name: {name}\n  labels:\n    study: {study}\n    run: {run}\n\
         spec:\n  backoffLimit: 3\n  template:\n    metadata:\n      labels:\n        study: {study}\n        run: {run}\n\
         \x20   spec:\n      restartPolicy: OnFailure\n      terminationGracePeriodSeconds: 60\n\
         \x20     securityContext:\n        fsGroup: 10001\n      containers:\n      - name: learner\n        image: {image}\n\
         \x20       command: [{command}]\n        ports:\n        - containerPort: {POD_PORT}\n\
         \x20       resources:\n          requests:\n            cpu: \"{cpus}\"\n\
         \x20       volumeMounts:\n        - name: config\n          mountPath: /config\n        - name: runs\n          mountPath: /runs\n\
         \x20     volumes:\n      - name: config\n        configMap:\n          name: {config_map}\n      - name: runs\n        persistentVolumeClaim:\n          claimName: {claim}\n",
        name = q(j.name),
        study = q(j.study),
        run = q(j.run),
        image = q(j.image),
        command = j.command,
        cpus = j.cpus,
        config_map = q(j.config_map),
        claim = q(j.claim),
    )
}

fn actor_deployment(job: &str, study: &str, service: &str, replicas: usize, image: &str) -> String {
    let name = k8s_name(&[job, "actors"]);
    let learner = format!("http://{service}:{POD_PORT}");
    format!(
        "apiVersion: apps/v1\nkind: Deployment\nmetadata:\n  name: {name}\n  labels:\n    study: {study}\n\
         spec:\n  replicas: {replicas}\n  selector:\n    matchLabels:\n      app: {name}\n  template:\n    metadata:\n      labels:\n        app: {name}\n\
         \x20   spec:\n      containers:\n      - name: actor\n        image: {image}\n        command: [\"actor\", \"work\", \"--learner\", {learner}]\n\
         \x20       resources:\n          requests:\n            cpu: \"1\"\n",
        name = q(&name),
        study = q(study),
        image = q(image),
        learner = q(&learner),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn object_names_are_dns_labels() {
        assert_eq!(k8s_name(&["Study_Small", "10-s1"]), "study-small-10-s1");
        assert!(k8s_name(&[&"x".repeat(80)]).len() <= 63);
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
    }
}
