//! A study whose arm branches from another arm's runs (`[[study.arms]] branch`; docs/training.md,
//! "Reproducible probes and branching"): the probe waits for its parent's checkpoint, starts from it, shares the
//! parent's rows up to there, and the report reads it like any other run.

use std::path::Path;
use std::time::Duration;

use integration_tests::{csv_rows, keep_results, scratch_dir, test_config, LearnerProcess};

const STUDY_LIMIT: Duration = Duration::from_secs(300);

/// The tiny study in deterministic mode, one level (3 demonstrations) and one seed, with an arm
/// `base` and an arm `probe` that branches from it at step 100 with a cloning term online.
fn branching_study(dir: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(test_config("tiny-study"))
        .unwrap()
        .replace(
            "demo_episodes = [0, 3]\nseeds = [1, 2]",
            "demo_episodes = [3]\nseeds = [1]",
        )
        .replace("[schedule]\n", "[schedule]\ndeterministic = true\n")
        + "\n[[study.arms]]\nname = \"base\"\n\n[[study.arms]]\nname = \"probe\"\n\
           branch = { from = \"base\", step = 100 }\n\
           set = { finetune = { bc_weight = 0.5, bc_decay_updates = 200 } }\n";
    let path = dir.join("branching-study.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The rows of `csv` whose first column is at most `limit`.
fn rows_upto(csv: &Path, limit: u64) -> Vec<Vec<String>> {
    csv_rows(csv)
        .into_iter()
        .filter(|r| r[0].parse::<u64>().unwrap() <= limit)
        .collect()
}

#[test]
fn a_probe_arm_branches_from_its_parent_arm_and_shares_its_first_rows() {
    let dir = scratch_dir("study-branches");
    let config = branching_study(&dir);
    let args = [
        "study",
        "--config",
        config.to_str().unwrap(),
        "--local-actors",
        "1",
        "--parallel",
        "2",
    ];
    let mut study = LearnerProcess::spawn(&args, Some(&dir), &[]);
    let status = study
        .wait_exit(STUDY_LIMIT)
        .expect("the study did not finish");
    assert!(status.success(), "study failed: {status}");
    let root = dir.join("runs").join("tiny-study");
    let (base, probe) = (root.join("base-3-s1"), root.join("probe-3-s1"));
    let probe_config: toml::Table = std::fs::read_to_string(probe.join("config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let branch = probe_config["branch"]
        .as_table()
        .expect("[branch] recorded");
    let (steps, updates) = (
        branch["env_steps"].as_integer().unwrap() as u64,
        branch["updates"].as_integer().unwrap() as u64,
    );
    assert!(
        (100..300).contains(&steps),
        "branched at the first snapshot past 100: {steps}"
    );
    assert!(branch["parent"].as_str().unwrap().ends_with("base-3-s1"));
    let (base_metrics, probe_metrics) = (base.join("metrics.csv"), probe.join("metrics.csv"));
    assert_eq!(
        rows_upto(&base_metrics, updates),
        rows_upto(&probe_metrics, updates)
    );
    let after = |rows: Vec<Vec<String>>| -> Vec<Vec<String>> {
        rows.into_iter().map(|r| r[..6].to_vec()).collect()
    };
    assert_ne!(
        after(csv_rows(&base_metrics)),
        after(csv_rows(&probe_metrics)),
        "the probe's cloning term changes its updates after the branch"
    );
    let (base_eval, probe_eval) = (base.join("eval.csv"), probe.join("eval.csv"));
    assert_eq!(rows_upto(&base_eval, steps), rows_upto(&probe_eval, steps));
    assert!(rows_upto(&probe_eval, u64::MAX).len() > rows_upto(&probe_eval, steps).len());
    let report = std::fs::read_to_string(root.join("report.md")).unwrap();
    assert!(report.contains("probe"), "the report names the probe arm");

    // Kept without checkpoints (scripts/keep-results.sh) but for the one a branch starts from, and
    // restored with a second probe arm: the finished runs are skipped, the new probe starts from
    // the kept checkpoint.
    let restored = dir.join("restored");
    let kept = restored.join("runs").join("tiny-study");
    keep_results(&root, &kept);
    let checkpoint = kept.join("base-3-s1").join("checkpoints");
    assert!(
        !checkpoint.join("latest").exists(),
        "kept as finished, not as resumable"
    );
    let kept_dirs = std::fs::read_dir(&checkpoint).unwrap().count();
    assert_eq!(kept_dirs, 1, "the branch point only");
    assert!(!kept.join("probe-3-s1").join("checkpoints").exists());
    let second = std::fs::read_to_string(&config).unwrap()
        + "\n[[study.arms]]\nname = \"probe2\"\nbranch = { from = \"base\", step = 100 }\n\
           set = { finetune = { demo_share = 0.5 } }\n";
    let second_path = dir.join("second.toml");
    std::fs::write(&second_path, second).unwrap();
    let args = [
        "study",
        "--config",
        second_path.to_str().unwrap(),
        "--local-actors",
        "1",
    ];
    let mut again = LearnerProcess::spawn(&args, Some(&restored), &[]);
    let status = again
        .wait_exit(STUDY_LIMIT)
        .expect("the second study did not finish");
    assert!(status.success(), "second study failed: {status}");
    let probe2 = kept.join("probe2-3-s1");
    assert_eq!(
        rows_upto(&base_metrics, updates),
        rows_upto(&probe2.join("metrics.csv"), updates),
        "the new probe starts where the kept checkpoint was"
    );
}
