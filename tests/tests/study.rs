//! The study end to end with real processes: `learner study` runs every level × seed as a
//! `learner train` child with its local actors, `learner report` draws every file; a killed study
//! resumes without redoing finished runs; the emitted cluster jobs parse.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use integration_tests::{csv_rows, scratch_dir, test_config, workspace_binary, LearnerProcess};

const STUDY_LIMIT: Duration = Duration::from_secs(400);
const RUNS: [&str; 4] = ["0-s1", "3-s1", "0-s2", "3-s2"];
/// The runs of the tiny study with arms ([`tiny_study_with_arms`]), in the study's order.
const ARM_RUNS: [&str; 6] = [
    "paper-0-s1",
    "paper-3-s1",
    "safe-3-s1",
    "paper-0-s2",
    "paper-3-s2",
    "safe-3-s2",
];
const FIGURES: [&str; 7] = [
    "heatmap.png",
    "learning_curves.png",
    "training_energy.png",
    "boxplots.png",
    "case_timeseries.png",
    "case_mean_std.png",
    "flow.png",
];

/// Width and height of a PNG, checking its signature.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    let word = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (word(16), word(20))
}

/// `(env_steps, evaluated)` of the newest checkpoint of a run folder.
fn run_progress(run: &Path) -> Option<(u64, bool)> {
    let latest = std::fs::read_to_string(run.join("checkpoints").join("latest")).ok()?;
    let state: toml::Value = std::fs::read_to_string(
        run.join("checkpoints")
            .join(latest.trim())
            .join("run_state.toml"),
    )
    .ok()?
    .parse()
    .ok()?;
    let steps = state["env_steps"].as_integer()? as u64;
    let evaluated =
        state.get("evaluated_snapshot").and_then(|v| v.as_integer()) == Some(steps as i64);
    Some((steps, evaluated))
}

/// The tiny study with two arms: `paper` on both levels and `safe` (the fine-tuning preset, its
/// update counts scaled to the tiny run) on 3 demonstrations only; `safe` alone has a learning
/// curve figure of its own.
fn tiny_study_with_arms(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(test_config("tiny-study"))
        .unwrap()
        .replace(
            "[study.report]\n",
            "[study.report]\ncurve_arms = [\"safe\"]\n",
        )
        + "\n[[study.arms]]\nname = \"paper\"\n\n[[study.arms]]\nname = \"safe\"\n\
           demo_episodes = [3]\nset = { finetune = { preset = \"safe\", critic_td_updates = 20, \
           critic_warmup_updates = 20, bc_hold_updates = 50, bc_decay_updates = 100 } }\n";
    let path = dir.join("tiny-study.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn study(dir: &Path, config: &Path, extra: &[&str]) -> LearnerProcess {
    let mut args = vec![
        "study",
        "--config",
        config.to_str().unwrap(),
        "--local-actors",
        "1",
    ];
    args.extend_from_slice(extra);
    LearnerProcess::spawn(&args, Some(dir), &[])
}

fn study_dir(dir: &Path) -> PathBuf {
    dir.join("runs").join("tiny-study")
}

#[test]
fn a_tiny_study_runs_every_level_and_seed_and_writes_every_figure() {
    let dir = scratch_dir("study");
    let mut learner = study(&dir, &tiny_study_with_arms(&dir), &["--parallel", "2"]);
    let status = learner
        .wait_exit(STUDY_LIMIT)
        .expect("the study did not finish");
    assert!(status.success(), "study failed: {status}");
    let root = study_dir(&dir);
    for run in ARM_RUNS {
        let (steps, evaluated) =
            run_progress(&root.join(run)).unwrap_or_else(|| panic!("{run}: no checkpoint"));
        assert!(
            steps >= 300 && evaluated,
            "{run} did not finish: {steps} steps"
        );
    }
    // Identical inflow for every run: the same cases and boxes; references evaluated once.
    let eval: Vec<Vec<Vec<String>>> = ARM_RUNS
        .iter()
        .map(|r| csv_rows(&root.join(r).join("eval.csv")))
        .collect();
    let cases = |rows: &[Vec<String>]| -> BTreeSet<(String, String, String, String)> {
        rows.iter()
            .map(|r| (r[3].clone(), r[4].clone(), r[5].clone(), r[6].clone()))
            .collect()
    };
    assert_eq!(cases(&eval[0]).len(), 4, "2 speeds x 2 directions x 1 box");
    assert!(eval.iter().all(|rows| cases(rows) == cases(&eval[0])));
    let references = |rows: &[Vec<String>]| rows.iter().filter(|r| r[1] != "policy").count();
    assert_eq!(
        references(&eval[0]),
        8,
        "greedy and lut on 4 cases, in the first run"
    );
    assert!(
        eval[1..].iter().all(|rows| references(rows) == 0),
        "references evaluated once per study"
    );
    for row in eval[0].iter().filter(|r| r[1] == "greedy") {
        assert_eq!(
            row[8].parse::<f64>().unwrap(),
            0.0,
            "Greedy against the zero-yaw farm: {row:?}"
        );
    }
    // Every round stored its per-step series.
    for run in ARM_RUNS {
        let series: Vec<_> = std::fs::read_dir(root.join(run).join("evaluation"))
            .unwrap()
            .collect();
        assert!(series.len() >= 3, "{run}: rounds at 0 and two snapshots");
    }
    // The seeds' initial policies differ (network and BC streams follow the run seed).
    let initial = |rows: &[Vec<String>]| -> Vec<String> {
        rows.iter()
            .filter(|r| r[0] == "0" && r[1] == "policy")
            .map(|r| r[8].clone())
            .collect()
    };
    assert_ne!(
        initial(&eval[1]),
        initial(&eval[4]),
        "paper-3-s1 and paper-3-s2 start alike"
    );
    // The arms of one seed share its pretraining and its evaluation stream: the same start.
    assert_eq!(
        initial(&eval[1]),
        initial(&eval[2]),
        "paper-3-s1 and safe-3-s1 start from the same pretrained policy"
    );

    let summary = std::fs::read_to_string(root.join("summary.csv")).unwrap();
    let mut lines = summary.lines();
    assert_eq!(
        lines.next(),
        Some("arm,demo_episodes,seed,snapshot_step,controller,mean_gain_pct")
    );
    // Without the arm column: `demo_episodes, seed, snapshot_step, controller, mean_gain_pct`.
    let with_arm: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let arms: BTreeSet<&str> = with_arm.iter().map(|r| r[0]).collect();
    assert_eq!(arms, BTreeSet::from(["all", "paper", "safe"]), "{arms:?}");
    let rows: Vec<Vec<&str>> = with_arm.iter().map(|r| r[1..].to_vec()).collect();
    let snapshots: BTreeSet<&str> = rows
        .iter()
        .filter(|r| r[3] == "policy")
        .map(|r| r[2])
        .collect();
    assert!(snapshots.len() >= 3, "{snapshots:?}");
    for run in ARM_RUNS {
        let (arm, level_seed) = run.split_once('-').unwrap();
        let (level, seed) = level_seed.split_once("-s").unwrap();
        let own = with_arm
            .iter()
            .filter(|r| r[0] == arm && r[1] == level && r[2] == seed && r[4] == "policy")
            .count();
        assert!(own >= 3, "{run}: {own} summary rows");
    }
    let all = rows
        .iter()
        .filter(|r| r[1] == "all" && r[3] == "policy")
        .count();
    let std = rows
        .iter()
        .filter(|r| r[1] == "all" && r[3] == "policy_std")
        .count();
    assert!(
        all >= 9 && all == std,
        "mean and std over seeds per arm, level and snapshot"
    );
    assert!(rows.iter().any(|r| r[0] == "all" && r[3] == "lut"));
    // The training energy of every arm × level past step 0, per seed and over seeds.
    let energy = |name: &str| {
        rows.iter()
            .filter(|r| r[1] == "all" && r[3] == name)
            .count()
    };
    assert!(energy("training_energy") >= 6, "{rows:?}");
    assert_eq!(energy("training_energy"), energy("training_energy_std"));
    assert!(rows
        .iter()
        .any(|r| r[0] == "all" && r[3] == "greedy" && r[4].parse::<f64>().unwrap() == 0.0));
    for figure in FIGURES.iter().chain(&["learning_curves_selected.png"]) {
        let (w, h) = png_size(&root.join(figure));
        assert!(w >= 400 && h >= 200, "{figure}: {w} x {h}");
    }
    let report = std::fs::read_to_string(root.join("report.md")).unwrap();
    for needle in [
        "| group |",
        "safe · 3",
        "reaches the LUT at",
        "LUT",
        "config hash",
        "TD loss / mean Q",
        "Against the paper",
        "flow.png",
        "learning_curves_selected.png",
    ] {
        assert!(report.contains(needle), "report.md lacks {needle}");
    }
    // `learner report` on its own, for one run folder, into another folder.
    let out = dir.join("single");
    let status = Command::new(workspace_binary("learner"))
        .args([
            "report",
            root.join("paper-0-s1").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .env_remove("LD_LIBRARY_PATH")
        .status()
        .unwrap();
    assert!(status.success());
    assert!(FIGURES.iter().all(|f| out.join(f).is_file()));

    // Results kept without checkpoints (scripts/keep-results.sh), restored into a fresh folder: the
    // study counts every run as finished and the report draws all but the case figures.
    let kept = dir.join("kept");
    integration_tests::keep_results(&root, &kept);
    assert!(!kept.join("paper-0-s1").join("checkpoints").exists());
    let kept_series = |run: &str| -> Vec<String> {
        std::fs::read_dir(kept.join(run).join("evaluation"))
            .map(|entries| {
                entries
                    .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default()
    };
    assert_eq!(
        kept_series("paper-0-s1"),
        ["step_0.series"],
        "the round with the references' episodes, and no other"
    );
    assert!(ARM_RUNS[1..].iter().all(|r| kept_series(r).is_empty()));
    let restored = dir.join("restored");
    let restored_study = restored.join("runs").join("tiny-study");
    std::fs::create_dir_all(restored_study.parent().unwrap()).unwrap();
    std::fs::rename(&kept, &restored_study).unwrap();
    let output = Command::new(workspace_binary("learner"))
        .args([
            "study",
            "--config",
            tiny_study_with_arms(&dir).to_str().unwrap(),
            "--local-actors",
            "1",
        ])
        .current_dir(&restored)
        .env_remove("LD_LIBRARY_PATH")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{log}");
    assert_eq!(
        log.matches("finished already; skipped").count(),
        ARM_RUNS.len(),
        "{log}"
    );
    assert!(!log.contains("run started"), "{log}");
    for figure in &FIGURES[..3] {
        assert!(restored_study.join(figure).is_file(), "{figure}");
    }
    let summary = std::fs::read_to_string(restored_study.join("summary.csv")).unwrap();
    let original = std::fs::read_to_string(root.join("summary.csv")).unwrap();
    assert_eq!(summary, original, "the same summary from the kept results");
}

#[test]
fn a_study_with_population_trains_its_runs_in_one_learner_and_reports_them_alike() {
    let dir = scratch_dir("study-population");
    let root = study_dir(&dir);
    let mut learner = study(&dir, &test_config("tiny-study"), &["--population", "4"]);
    let status = learner
        .wait_exit(STUDY_LIMIT)
        .expect("the study did not finish");
    assert!(status.success(), "study failed: {status}");
    for run in RUNS {
        let (steps, evaluated) =
            run_progress(&root.join(run)).unwrap_or_else(|| panic!("{run}: no checkpoint"));
        assert!(steps >= 300 && evaluated, "{run}: {steps} steps");
    }
    // One learner process for the four runs: one attempt each, started together.
    let attempts = csv_rows(&root.join("study_runs.csv"));
    assert_eq!(attempts.len(), 4, "{attempts:?}");
    assert!(attempts
        .iter()
        .all(|a| a[1] == attempts[0][1] && a[3] == "finished"));
    let note = std::fs::read_to_string(root.join("3-s2").join("train.log")).unwrap();
    assert!(note.contains("trained in a population"), "{note}");
    // The references once, in the first run, as a study without populations has them.
    let eval: Vec<Vec<Vec<String>>> = RUNS
        .iter()
        .map(|r| csv_rows(&root.join(r).join("eval.csv")))
        .collect();
    let references = |rows: &[Vec<String>]| rows.iter().filter(|r| r[1] != "policy").count();
    assert_eq!(references(&eval[0]), 8, "greedy and lut on 4 cases");
    assert!(eval[1..].iter().all(|rows| references(rows) == 0));
    let initial = |rows: &[Vec<String>]| -> Vec<String> {
        rows.iter()
            .filter(|r| r[0] == "0" && r[1] == "policy")
            .map(|r| r[8].clone())
            .collect()
    };
    assert_eq!(initial(&eval[1]).len(), 4);
    assert_ne!(
        initial(&eval[1]),
        initial(&eval[3]),
        "3-s1 and 3-s2 start apart"
    );
    assert!(FIGURES.iter().all(|f| root.join(f).is_file()));
    assert!(root.join("summary.csv").is_file() && root.join("report.md").is_file());
}

#[test]
fn a_killed_study_resumes_and_does_not_redo_finished_runs() {
    let dir = scratch_dir("study-resume");
    let root = study_dir(&dir);
    let mut first = study(&dir, &test_config("tiny-study"), &["--parallel", "1"]);
    let deadline = Instant::now() + STUDY_LIMIT;
    // Kill the whole process group once the study has recorded the first run as finished and has
    // started the second.
    let recorded = |run: &str| {
        std::fs::read_to_string(root.join("study_runs.csv"))
            .is_ok_and(|t| t.lines().any(|l| l.starts_with(&format!("{run},"))))
    };
    while !(recorded("0-s1") && root.join("3-s1").join("train.log").is_file()) {
        assert!(Instant::now() < deadline, "the first run did not finish");
        if let Some(status) = first.wait_exit(Duration::from_millis(100)) {
            panic!("the study ended before it could be killed: {status}");
        }
    }
    first.kill_group();
    let finished_eval = std::fs::read(root.join("0-s1").join("eval.csv")).unwrap();
    let finished_at = std::fs::metadata(root.join("0-s1").join("eval.csv"))
        .unwrap()
        .modified()
        .unwrap();

    let mut second = study(&dir, &test_config("tiny-study"), &["--parallel", "2"]);
    let status = second
        .wait_exit(STUDY_LIMIT)
        .expect("the resumed study did not finish");
    assert!(status.success(), "{status}");
    assert_eq!(
        std::fs::read(root.join("0-s1").join("eval.csv")).unwrap(),
        finished_eval
    );
    assert_eq!(
        std::fs::metadata(root.join("0-s1").join("eval.csv"))
            .unwrap()
            .modified()
            .unwrap(),
        finished_at,
        "the finished run was not touched"
    );
    let attempts = csv_rows(&root.join("study_runs.csv"));
    let of = |run: &str| attempts.iter().filter(|a| a[0] == run).count();
    assert_eq!(of("0-s1"), 1, "0-s1 ran once: {attempts:?}");
    for run in RUNS {
        let (steps, evaluated) = run_progress(&root.join(run)).unwrap();
        assert!(steps >= 300 && evaluated, "{run}");
        // One evaluation row per case and controller and snapshot: nothing doubled by the kill.
        let rows = csv_rows(&root.join(run).join("eval.csv"));
        let keys: BTreeSet<(String, String, String)> = rows
            .iter()
            .map(|r| (r[0].clone(), r[1].clone(), r[3].clone()))
            .collect();
        assert_eq!(keys.len(), rows.len(), "{run}: duplicated evaluation rows");
    }
    assert!(FIGURES.iter().all(|f| root.join(f).is_file()));
}

#[test]
fn emitted_slurm_and_kubernetes_jobs_parse() {
    let dir = scratch_dir("study-emit");
    let config = test_config("tiny-study");
    let learner = workspace_binary("learner");
    let emit = |kind: &str, out: &Path, extra: &[&str]| {
        let status = Command::new(&learner)
            .args([
                "study",
                "--config",
                config.to_str().unwrap(),
                "--emit",
                kind,
                out.to_str().unwrap(),
            ])
            .args(extra)
            .env_remove("LD_LIBRARY_PATH")
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(status.success(), "--emit {kind}");
    };
    let slurm = dir.join("slurm");
    emit("slurm", &slurm, &["--local-actors", "2"]);
    for script in ["study.sbatch", "report.sbatch"] {
        let status = Command::new("bash")
            .arg("-n")
            .arg(slurm.join(script))
            .status()
            .unwrap();
        assert!(status.success(), "{script} does not parse");
    }
    let sbatch = std::fs::read_to_string(slurm.join("study.sbatch")).unwrap();
    assert!(sbatch.contains("#SBATCH --array=0-3") && sbatch.contains("--cpus-per-task=3"));
    assert_eq!(
        std::fs::read_to_string(slurm.join("runs.txt"))
            .unwrap()
            .lines()
            .count(),
        4
    );

    for (folder, extra, services) in [
        ("k8s-local", vec![], 0),
        ("k8s-pool", vec!["--remote-actors", "3"], 4),
    ] {
        let out = dir.join(folder);
        emit("k8s", &out, &extra);
        let mut kinds = std::collections::BTreeMap::<String, usize>::new();
        for entry in std::fs::read_dir(&out).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            let doc: serde_yaml::Value =
                serde_yaml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let kind = doc["kind"]
                .as_str()
                .unwrap_or_else(|| panic!("{}: no kind", path.display()));
            *kinds.entry(kind.to_string()).or_default() += 1;
            if kind == "Job" {
                let command = &doc["spec"]["template"]["spec"]["containers"][0]["command"];
                assert_eq!(command[0].as_str(), Some("learner"), "{}", path.display());
            }
            if kind == "ConfigMap" {
                let study = doc["data"]["study.toml"].as_str().unwrap();
                assert!(
                    study.contains("tiny-study"),
                    "the ConfigMap carries the config"
                );
            }
        }
        assert_eq!(
            kinds.get("Job"),
            Some(&5),
            "{folder}: 4 runs and the report: {kinds:?}"
        );
        assert_eq!(kinds.get("ConfigMap"), Some(&1));
        assert_eq!(kinds.get("PersistentVolumeClaim"), Some(&1));
        assert_eq!(kinds.get("Service").copied().unwrap_or(0), services);
        assert_eq!(kinds.get("Deployment").copied().unwrap_or(0), services);
    }
}
