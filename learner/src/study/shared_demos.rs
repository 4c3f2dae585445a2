//! Demonstrations shared between the runs of a study. Runs with the same run seed, level,
//! environment and demonstration yaw range collect the same expert episodes (each episode's seed derives from the run seed and
//! its index, `crate::trainer::seeds`, and the expert is the actors' own), as the arms of one seed
//! do. A fresh run without demonstrations of its own takes a copy of such a sibling's finished set
//! instead of collecting it again; the run then reuses it as it would reuse its own (see
//! `collect_demonstrations` in `crate::orchestrator`). A fresh run whose sibling is
//! running and still collecting the set waits for it ([`collecting_sibling`]): the study starts
//! another run meanwhile, so the same episodes are not simulated twice at the same time.

use std::path::Path;

use anyhow::Context;
use common::demos::DemoSet;

use crate::records::config::RunConfig;
use crate::study::plan::PlannedRun;

/// Whether runs of `a` and `b` collect the same demonstrations.
pub fn same_demonstrations(a: &RunConfig, b: &RunConfig) -> bool {
    a.schedule.demo_episodes > 0
        && a.seed == b.seed
        && a.schedule.demo_episodes == b.schedule.demo_episodes
        && a.env == b.env
        && a.pretrain.initial_yaw_range_deg == b.pretrain.initial_yaw_range_deg
}

/// The names of the other runs of `runs` that collect the demonstrations `run` collects (a
/// branch collects none: it starts from its parent's checkpoint).
pub fn siblings(run: &PlannedRun, runs: &[PlannedRun]) -> Vec<String> {
    runs.iter()
        .filter(|other| other.name != run.name && other.branch.is_none())
        .filter(|other| same_demonstrations(&run.config, &other.config))
        .map(|other| other.name.clone())
        .collect()
}

/// Copies into `run`'s folder the demonstrations of the first of `siblings` (run folders in
/// `study_dir`) that holds a complete set, if `run` has none yet; returns that sibling's name.
/// A sibling's file that does not read back whole, or holds fewer episodes, is passed over.
pub fn borrow(
    study_dir: &Path,
    run: &PlannedRun,
    siblings: &[String],
) -> anyhow::Result<Option<String>> {
    let wanted = run.config.schedule.demo_episodes;
    let target = demos_file(study_dir, &run.name);
    if wanted == 0 || target.exists() {
        return Ok(None);
    }
    for sibling in siblings {
        if !holds_complete_set(study_dir, sibling, wanted) {
            continue;
        }
        let source = demos_file(study_dir, sibling);
        let folder = target.parent().expect("demos.bin lies in a folder");
        std::fs::create_dir_all(folder)
            .with_context(|| format!("creating {}", folder.display()))?;
        let partial = target.with_extension("bin.partial");
        std::fs::copy(&source, &partial)
            .with_context(|| format!("copying {} to {}", source.display(), partial.display()))?;
        std::fs::rename(&partial, &target)
            .with_context(|| format!("renaming {}", partial.display()))?;
        return Ok(Some(sibling.clone()));
    }
    Ok(None)
}

/// The first of `running` (names of runs whose learners are running now) that is one of
/// `siblings` and has not yet written all the demonstrations `run` needs; `None` when `run` has a
/// set of its own, needs none, or no running sibling is collecting one.
pub fn collecting_sibling<'a>(
    study_dir: &Path,
    run: &PlannedRun,
    siblings: &[String],
    mut running: impl Iterator<Item = &'a str>,
) -> Option<&'a str> {
    let wanted = run.config.schedule.demo_episodes;
    if wanted == 0 || demos_file(study_dir, &run.name).exists() {
        return None;
    }
    running.find(|name| {
        siblings.iter().any(|s| s == name) && !holds_complete_set(study_dir, name, wanted)
    })
}

/// Whether run folder `run` of `study_dir` holds a demonstration file that reads back whole with
/// at least `wanted` episodes.
fn holds_complete_set(study_dir: &Path, run: &str, wanted: u64) -> bool {
    let file = demos_file(study_dir, run);
    file.is_file() && DemoSet::read(&file).is_ok_and(|set| set.episodes.len() as u64 >= wanted)
}

/// `<study>/<run>/demos/demos.bin` (as `crate::records::dir::RunDir::demos` names it).
fn demos_file(study_dir: &Path, run: &str) -> std::path::PathBuf {
    study_dir.join(run).join("demos").join("demos.bin")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::plan::shipped_plan;
    use common::transitions::{StepEnd, Transitions};

    fn finetune_study() -> Vec<PlannedRun> {
        shipped_plan("finetune-study.toml")
    }

    fn demo_set(episodes: usize) -> DemoSet {
        let mut episode = Transitions::new(3, 2);
        episode.push(
            &[0.1, 0.2, 0.3],
            &[0.5, -0.5],
            0.01,
            &[0.2, 0.3, 0.4],
            StepEnd::Truncated,
        );
        DemoSet {
            obs_dim: 3,
            act_dim: 2,
            episodes: vec![episode; episodes],
        }
    }

    #[test]
    fn the_arms_of_one_seed_share_their_demonstrations_and_other_seeds_do_not() {
        let runs = finetune_study();
        let paper = runs.iter().find(|r| r.name == "paper-50-s1").unwrap();
        let names = siblings(paper, &runs);
        assert_eq!(
            names.len(),
            9,
            "the other arms with 50 demonstrations in the same environment: {names:?}"
        );
        assert!(names.iter().all(|n| n.ends_with("-50-s1")), "{names:?}");
        let wide = runs.iter().find(|r| r.name == "safe_wide-50-s1").unwrap();
        assert!(
            !names.contains(&wide.name) && siblings(wide, &runs).is_empty(),
            "demonstrations from other initial yaws are a set of their own"
        );
        let none = runs.iter().find(|r| r.name == "none-0-s1").unwrap();
        assert!(
            siblings(none, &runs).is_empty(),
            "no demonstrations to share"
        );
    }

    #[test]
    fn branches_are_nobodys_demonstration_siblings() {
        let runs = shipped_plan("finetune-v2-probes.toml");
        let alpha = runs
            .iter()
            .find(|r| r.name == "safe_ln_alpha-50-s1")
            .unwrap();
        let names = siblings(alpha, &runs);
        let branches: Vec<&str> = runs
            .iter()
            .filter(|r| r.branch.is_some())
            .map(|r| r.name.as_str())
            .collect();
        assert!(
            branches.contains(&"safe_ln_penalty_long-50-s1"),
            "{branches:?}"
        );
        assert!(
            names.iter().all(|n| !branches.contains(&n.as_str())),
            "a running branch would hold a fresh run back forever: {names:?}"
        );
        assert!(names.contains(&"paper-50-s1".to_string()), "{names:?}");
    }

    #[test]
    fn a_fresh_run_copies_a_complete_set_and_passes_over_broken_ones() {
        let study = tempfile::tempdir().unwrap();
        let runs = finetune_study();
        let safe = runs.iter().find(|r| r.name == "safe-50-s1").unwrap();
        let siblings = ["paper-50-s1".to_string(), "actor_bc-50-s1".to_string()];
        assert_eq!(borrow(study.path(), safe, &siblings).unwrap(), None);
        // The first sibling's file is cut short (a set being written), the second's is whole.
        let broken = demos_file(study.path(), "paper-50-s1");
        std::fs::create_dir_all(broken.parent().unwrap()).unwrap();
        std::fs::write(&broken, b"WFDEMO").unwrap();
        let whole = demos_file(study.path(), "actor_bc-50-s1");
        std::fs::create_dir_all(whole.parent().unwrap()).unwrap();
        demo_set(49).write(&whole).unwrap();
        assert_eq!(
            borrow(study.path(), safe, &siblings).unwrap(),
            None,
            "49 episodes are not the 50 the run needs"
        );
        demo_set(50).write(&whole).unwrap();
        let from = borrow(study.path(), safe, &siblings).unwrap();
        assert_eq!(from.as_deref(), Some("actor_bc-50-s1"));
        let copied = demos_file(study.path(), "safe-50-s1");
        assert_eq!(
            std::fs::read(&copied).unwrap(),
            std::fs::read(&whole).unwrap()
        );
        assert_eq!(
            borrow(study.path(), safe, &siblings).unwrap(),
            None,
            "a run with demonstrations keeps its own"
        );
    }

    #[test]
    fn a_fresh_run_waits_while_a_running_sibling_is_still_collecting_its_set() {
        let study = tempfile::tempdir().unwrap();
        let runs = finetune_study();
        let safe = runs.iter().find(|r| r.name == "safe-50-s1").unwrap();
        let siblings = siblings(safe, &runs);
        let running = ["none-0-s1", "paper-50-s1", "paper-50-s2"];
        let waiting_for = || collecting_sibling(study.path(), safe, &siblings, running.into_iter());
        assert_eq!(waiting_for(), Some("paper-50-s1"), "nothing written yet");
        let file = demos_file(study.path(), "paper-50-s1");
        std::fs::create_dir_all(file.parent().unwrap()).unwrap();
        demo_set(20).write(&file).unwrap();
        assert_eq!(waiting_for(), Some("paper-50-s1"), "20 of 50 episodes");
        demo_set(50).write(&file).unwrap();
        assert_eq!(waiting_for(), None, "the set is whole: borrow copies it");
        let other_seed = ["paper-50-s2"];
        assert_eq!(
            collecting_sibling(study.path(), safe, &siblings, other_seed.into_iter()),
            None,
            "another seed's run collects other episodes"
        );
        let none = runs.iter().find(|r| r.name == "none-0-s1").unwrap();
        assert_eq!(
            collecting_sibling(study.path(), none, &siblings, running.into_iter()),
            None,
            "a run without demonstrations waits for nobody"
        );
    }
}
