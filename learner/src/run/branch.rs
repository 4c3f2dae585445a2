//! `learner train --branch-from RUN[/checkpoints/step_N] --name NEW [--set key=value]...`: a new
//! run that starts where another run was at one of its checkpoints (docs/training.md, "Reproducible
//! probes and branching").
//!
//! The new folder gets the parent's config with the changed keys (validated as a config file is),
//! the parent's demonstrations, its checkpoint (networks, optimiser state, replay buffer, counters
//! and, in deterministic mode, the policy versions its unfinished rounds need), and the rows of its
//! CSV files and evaluation series up to the branch point, so that the new run's curves and report
//! start where the parent was. It then continues as `--resume` of the new folder would: without
//! `--set` it repeats what the parent did after the checkpoint (bit for bit in deterministic
//! mode). `config.toml` (`[branch]`) and the copied `run_state.toml` record the parent and the
//! branch step.
//!
//! Keys that cannot change mid-run are refused, naming the key: what the checkpoint already holds
//! (the environment, network sizes and every other `[sac]` and `[replay]` setting, which are restored
//! from it), what ran before the branch point (`[pretrain]`, demonstrations, the fine-tuning
//! calibration that follows pretraining), the seeds, and the deterministic schedule itself.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

use crate::orchestrator::progress::RunProgress;
use crate::records::branch_point::BranchPoint;
use crate::records::config::RunConfig;
use crate::records::dir::RunDir;

/// Parts of a config (a key or a table: `env` covers `env.farm.nx`) that a branch keeps as its
/// parent had them, with the reason.
const FIXED_KEYS: &[(&str, &str)] = &[
    ("seed", "every stream of the checkpoint derives from it"),
    (
        "env",
        "the replay buffer and the networks were made for this environment",
    ),
    (
        "sac",
        "the SAC settings are restored from the checkpoint with the networks",
    ),
    (
        "replay",
        "the replay buffer is restored from the checkpoint",
    ),
    ("pretrain", "pretraining ran before the branch point"),
    (
        "schedule.demo_episodes",
        "the demonstrations were collected before the branch point",
    ),
    (
        "schedule.deterministic",
        "the mode of a run cannot change mid-run",
    ),
    (
        "schedule.episodes_in_flight",
        "the deterministic schedule cannot change mid-run",
    ),
    (
        "finetune.preset",
        "a preset sets calibration options too; set the online options one by one",
    ),
    (
        "finetune.alpha_start",
        "the fine-tuning calibration ran after pretraining",
    ),
    (
        "finetune.alpha_entropy_share",
        "the fine-tuning calibration ran after pretraining",
    ),
    (
        "finetune.target_entropy",
        "the fine-tuning calibration ran after pretraining",
    ),
    (
        "finetune.critic_td_updates",
        "the fine-tuning calibration ran after pretraining",
    ),
    (
        "finetune.target_entropy_scale",
        "the fine-tuning calibration ran after pretraining",
    ),
    (
        "finetune.seed",
        "the demonstration sampling stream continues from the checkpoint",
    ),
];

/// Keys inside the fixed parts that a branch may change all the same: `sac.learning_starts` is read
/// from the run's config by the update schedule, not from the checkpoint (a branch at step 0 with
/// `learning_starts = K` collects K steps with the pretrained policy before the first update: WSRL's
/// warm-up, Zhou et al. 2024).
const CHANGEABLE_KEYS: &[&str] = &["sac.learning_starts"];

/// The first key that `child` changes from `parent` although a branch cannot change it: the
/// full dotted key (e.g. `sac.hidden_sizes`) and the reason.
pub fn changed_fixed_key(
    parent: &toml::Table,
    child: &toml::Table,
) -> Option<(String, &'static str)> {
    let without_changeable = |table: &toml::Table| {
        let mut table = table.clone();
        for key in CHANGEABLE_KEYS {
            let (section, leaf) = key.split_once('.').expect("a dotted key");
            if let Some(toml::Value::Table(section)) = table.get_mut(section) {
                section.remove(leaf);
            }
        }
        table
    };
    let (parent, child) = (&without_changeable(parent), &without_changeable(child));
    FIXED_KEYS.iter().find_map(|(fixed, why)| {
        let key = first_difference(
            value_at(parent, fixed),
            value_at(child, fixed),
            fixed.to_string(),
        );
        key.map(|key| (key, *why))
    })
}

/// The value at dotted key `key` of `table`.
fn value_at<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut value = table.get(parts.next()?)?;
    for part in parts {
        value = value.as_table()?.get(part)?;
    }
    Some(value)
}

/// The dotted key of the first leaf in which `a` and `b` differ (`None`: equal).
fn first_difference(
    a: Option<&toml::Value>,
    b: Option<&toml::Value>,
    key: String,
) -> Option<String> {
    let empty = toml::Value::Table(toml::Table::new());
    let (a, b) = match (a, b) {
        (None, Some(toml::Value::Table(_))) => (Some(&empty), b),
        (Some(toml::Value::Table(_)), None) => (a, Some(&empty)),
        _ => (a, b),
    };
    match (a, b) {
        (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter()
                .find_map(|k| first_difference(x.get(k), y.get(k), format!("{key}.{k}")))
        }
        _ if a == b => None,
        _ => Some(key),
    }
}

/// A parent's checkpoint: the run folder and the checkpoint folder.
fn resolve(from: &Path) -> anyhow::Result<(RunDir, PathBuf)> {
    if from.join("manifest.toml").is_file() {
        let root = from
            .parent()
            .and_then(Path::parent)
            .filter(|_| from.parent().and_then(Path::file_name) == Some("checkpoints".as_ref()))
            .with_context(|| {
                format!(
                    "{} is not inside a run's checkpoints/ folder",
                    from.display()
                )
            })?;
        return Ok((RunDir::open(root)?, from.to_path_buf()));
    }
    let run = RunDir::open(from)?;
    let latest = run
        .latest_checkpoint()?
        .with_context(|| format!("{} has no checkpoint to branch from", from.display()))?;
    Ok((run, latest))
}

/// The parent's config text with `sets` (`key=value`, dotted keys) applied and `name` set; a key
/// that a branch cannot change is an error naming it.
pub fn apply_sets(parent_toml: &str, name: &str, sets: &[String]) -> anyhow::Result<toml::Table> {
    let parent = parent_table(parent_toml)?;
    let mut table = parent.clone();
    for set in sets {
        let (key, value) = set
            .split_once('=')
            .with_context(|| format!("--set {set}: expected key=value"))?;
        let key = key.trim();
        anyhow::ensure!(
            !["name", "branch", "study"].contains(&key.split('.').next().unwrap_or_default()),
            "--set {key}: not a setting a branch takes (the name is --name)"
        );
        let mut parts: Vec<&str> = key.split('.').collect();
        let last = parts
            .pop()
            .filter(|k| !k.is_empty())
            .with_context(|| format!("--set {set}: empty key"))?;
        let mut at = &mut table;
        for part in parts {
            let next = at
                .entry(part)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            at = next
                .as_table_mut()
                .with_context(|| format!("--set {key}: `{part}` is not a table"))?;
        }
        at.insert(last.to_string(), parse_value(value.trim()));
        if let Some((fixed, why)) = changed_fixed_key(&parent, &table) {
            bail!("--set {fixed}: cannot change in a branch ({why})");
        }
    }
    table.insert("name".into(), toml::Value::String(name.into()));
    Ok(table)
}

/// The parent's config as a table with every default filled in, so that a key a newer build
/// added (absent from an older parent's file) compares equal to its default rather than as a
/// change.
fn parent_table(parent_toml: &str) -> anyhow::Result<toml::Table> {
    let config = RunConfig::from_toml_str(parent_toml, "the parent's config.toml")?;
    Ok(toml::Table::try_from(&config)?)
}

/// A `--set` value: TOML (`0.5`, `true`, `[1, 2]`, `"text"`), else the text as a string.
fn parse_value(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.into()))
}

/// Creates the branched run `name` under `runs_dir` from `from` with `sets` applied; returns its
/// folder, ready for `--resume`.
pub fn create(
    from: &Path,
    name: &str,
    sets: &[String],
    runs_dir: &Path,
) -> anyhow::Result<PathBuf> {
    let (parent, checkpoint) = resolve(from)?;
    let parent_text = std::fs::read_to_string(parent.config())?;
    let table = apply_sets(&parent_text, name, sets)?;
    let label = format!("of branch {name} (the parent's config.toml with the --set keys)");
    let config = RunConfig::from_toml_str(&toml::to_string(&table)?, &label)?;
    let root = runs_dir.join(name);
    anyhow::ensure!(
        !root.exists(),
        "{} exists already; pick another --name",
        root.display()
    );
    start(&parent, &checkpoint, config, &root)?;
    Ok(root)
}

/// Creates the run folder `root` for `config`, a study arm's run that branches from the parent
/// run's checkpoint folder `checkpoint`; `config` must keep every setting a branch cannot change
/// (the error names the first it changes). A folder there without a checkpoint (a fresh start's
/// config) is replaced.
pub fn create_planned(checkpoint: &Path, config: RunConfig, root: &Path) -> anyhow::Result<()> {
    let (parent, checkpoint) = resolve(checkpoint)?;
    let parent_table = parent_table(&std::fs::read_to_string(parent.config())?)?;
    let child_table = toml::Table::try_from(&config)?;
    if let Some((key, why)) = changed_fixed_key(&parent_table, &child_table) {
        bail!(
            "run {} branches from {}, but its `{key}` differs, which a branch cannot change ({why})",
            config.name,
            parent.root().display()
        );
    }
    if root.exists() {
        anyhow::ensure!(
            RunDir::open(root)?.latest_checkpoint()?.is_none(),
            "{} holds a checkpoint already; resume it instead",
            root.display()
        );
        std::fs::remove_dir_all(root)?;
    }
    start(&parent, &checkpoint, config, root)
}

/// Writes the branched run's folder: `config` with its `[branch]` record, and the parent's
/// prefix.
fn start(
    parent: &RunDir,
    checkpoint: &Path,
    mut config: RunConfig,
    root: &Path,
) -> anyhow::Result<()> {
    let progress = RunProgress::load(checkpoint)?;
    let updates = crate::trainer::checkpoint::saved_updates(checkpoint)?;
    let point = BranchPoint {
        parent: parent.root().display().to_string(),
        checkpoint: checkpoint
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        env_steps: progress.env_steps,
        updates,
    };
    config.branch = Some(point.clone());
    let run = RunDir::create(root)?;
    std::fs::write(run.config(), config.to_toml_string())?;
    copy_prefix(parent, &run, &point, checkpoint, &progress)?;
    tracing::info!(parent = %point.parent, checkpoint = %point.checkpoint, env_steps = point.env_steps, updates, run = %root.display(), "branched");
    Ok(())
}

/// Copies what the parent had at the branch point into `run`.
fn copy_prefix(
    parent: &RunDir,
    run: &RunDir,
    point: &BranchPoint,
    checkpoint: &Path,
    progress: &RunProgress,
) -> anyhow::Result<()> {
    if parent.demos().is_file() {
        std::fs::copy(parent.demos(), run.demos())?;
    }
    for name in ["pretrain_policy.csv", "pretrain_critic.csv"] {
        if parent.csv(name).is_file() {
            std::fs::copy(parent.csv(name), run.csv(name))?;
        }
    }
    copy_rows(
        &parent.csv("metrics.csv"),
        &run.csv("metrics.csv"),
        |first| first <= point.updates,
    )?;
    for name in ["eval.csv", "training.csv"] {
        copy_rows(&parent.csv(name), &run.csv(name), |first| {
            first <= point.env_steps
        })?;
    }
    let series = parent.root().join("evaluation");
    if series.is_dir() {
        std::fs::create_dir_all(run.root().join("evaluation"))?;
        for entry in std::fs::read_dir(&series)? {
            let path = entry?.path();
            let step = path
                .file_stem()
                .and_then(|s| s.to_str())
                .and_then(|s| s.strip_prefix("step_"))
                .and_then(|s| s.parse::<u64>().ok());
            if step.is_some_and(|s| s <= point.env_steps) {
                std::fs::copy(
                    &path,
                    run.root()
                        .join("evaluation")
                        .join(path.file_name().expect("a file")),
                )?;
            }
        }
    }
    let into = run.root().join("checkpoints").join(&point.checkpoint);
    std::fs::create_dir_all(&into)?;
    for entry in std::fs::read_dir(checkpoint)? {
        let path = entry?.path();
        if path.is_file() {
            std::fs::copy(&path, into.join(path.file_name().expect("a file")))?;
        }
    }
    let mut progress = progress.clone();
    progress.branched_from = Some(point.clone());
    progress.save(&into)?;
    run.mark_latest(&into)
}

/// Copies the header and the rows of CSV `from` whose first column passes `keep` into `to`.
fn copy_rows(from: &Path, to: &Path, keep: impl Fn(u64) -> bool) -> anyhow::Result<()> {
    let Ok(text) = std::fs::read_to_string(from) else {
        return Ok(());
    };
    let mut lines = text.lines();
    let mut out = String::new();
    if let Some(header) = lines.next() {
        out.push_str(header);
        out.push('\n');
    }
    for line in lines {
        let first = line.split(',').next().and_then(|f| f.parse::<u64>().ok());
        if first.is_some_and(&keep) {
            out.push_str(line);
            out.push('\n');
        }
    }
    std::fs::write(to, out).with_context(|| format!("writing {}", to.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PARENT: &str = "name = \"p\"\nseed = 4\n[schedule]\ntotal_env_steps = 100\n";

    #[test]
    fn sets_change_dotted_keys_and_fixed_keys_are_refused_by_name() {
        let sets = [
            "finetune.bc_weight=0.5".to_string(),
            "finetune.bc_decay_updates=100".into(),
            "schedule.total_env_steps = 300".into(),
        ];
        let table = apply_sets(PARENT, "q", &sets).unwrap();
        let config = RunConfig::from_toml_str(&toml::to_string(&table).unwrap(), "t").unwrap();
        assert_eq!(config.name, "q");
        assert_eq!(config.finetune.bc_weight, Some(0.5));
        assert_eq!(config.schedule.total_env_steps, 300);
        assert_eq!(config.seed, 4);
        for key in [
            "sac.hidden_sizes=[8]",
            "env.farm.nx=3",
            "schedule.deterministic=true",
            "seed=2",
        ] {
            let error = apply_sets(PARENT, "q", &[key.into()])
                .unwrap_err()
                .to_string();
            let name = key.split('=').next().unwrap();
            assert!(error.contains(&format!("--set {name}")), "{error}");
        }
        let warm_up = apply_sets(PARENT, "q", &["sac.learning_starts=5000".into()]).unwrap();
        assert_eq!(warm_up["sac"]["learning_starts"].as_integer(), Some(5000));
        let typo = apply_sets(PARENT, "q", &["finetune.bc_wieght=0.5".into()]).unwrap();
        let error = RunConfig::from_toml_str(&toml::to_string(&typo).unwrap(), "t").unwrap_err();
        assert!(format!("{error:#}").contains("bc_wieght"), "{error:#}");
        assert_eq!(parse_value("lut"), toml::Value::String("lut".into()));
    }

    #[test]
    fn a_key_missing_from_an_older_parent_equals_its_default() {
        // PARENT names no `sac.critic_layer_norm`: an older build's config.toml.
        let same = apply_sets(PARENT, "q", &["sac.critic_layer_norm=false".into()]).unwrap();
        assert_eq!(same["sac"]["critic_layer_norm"].as_bool(), Some(false));
        let error = apply_sets(PARENT, "q", &["sac.critic_layer_norm=true".into()]).unwrap_err();
        assert!(
            error.to_string().contains("sac.critic_layer_norm"),
            "{error}"
        );
    }
}
