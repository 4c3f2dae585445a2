//! `learner study --population P`: the study's runs in groups of up to P that train as one
//! population each (`learner train --population`, docs/training.md "Populations").
//!
//! Runs go together when they may (`crate::records::population`: they differ only in seed, arm label
//! and demonstration level) and stand at the same place: all fresh, or all resumed from
//! checkpoints at one update count (the checkpoints a population wrote together). Groups keep
//! the study's run order; a run that fits no open group starts a new one.

use crate::records::population::shared_settings;
use crate::study::runner::Launch;

/// `launches` in groups of at most `population` (at least one) that can train together.
pub fn group(launches: Vec<Launch>, population: usize) -> Vec<Vec<Launch>> {
    let population = population.max(1);
    let mut groups: Vec<(String, Vec<Launch>)> = Vec::new();
    for launch in launches {
        // A run that starts as a branch starts when its parent is there: alone.
        let alone = match (&launch.run.branch, launch.resume) {
            (Some(_), false) => launch.run.name.clone(),
            _ => String::new(),
        };
        let key = format!(
            "{}\nresume={} updates={} {alone}",
            shared_settings(&launch.run.config).to_toml_string(),
            launch.resume,
            launch.updates_done
        );
        match groups
            .iter_mut()
            .find(|(k, members)| *k == key && members.len() < population)
        {
            Some((_, members)) => members.push(launch),
            None => groups.push((key, vec![launch])),
        }
    }
    groups.into_iter().map(|(_, members)| members).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::config::RunConfig;
    use crate::study::plan::PlannedRun;

    fn launch(name: &str, seed: u64, learning_rate: f64, resume: bool) -> Launch {
        let mut config = RunConfig::quick();
        config.name = name.into();
        config.seed = seed;
        config.sac.learning_rate = learning_rate;
        Launch {
            run: PlannedRun {
                name: name.into(),
                arm: String::new(),
                demo_episodes: config.schedule.demo_episodes,
                seed,
                config,
                branch: None,
            },
            resume,
            env_steps_done: 0,
            updates_done: 0,
            demo_siblings: Vec::new(),
        }
    }

    #[test]
    fn compatible_runs_in_the_same_state_share_a_group_of_at_most_p() {
        let launches = vec![
            launch("a", 1, 1e-3, false),
            launch("b", 2, 1e-3, false),
            launch("other", 3, 5e-4, false),
            launch("c", 4, 1e-3, false),
            launch("resumed", 5, 1e-3, true),
            launch("d", 6, 1e-3, false),
        ];
        let names = |groups: &[Vec<Launch>]| -> Vec<Vec<String>> {
            groups
                .iter()
                .map(|g| g.iter().map(|l| l.run.name.clone()).collect())
                .collect()
        };
        let groups = group(launches.clone(), 3);
        assert_eq!(
            names(&groups),
            vec![
                vec!["a", "b", "c"],
                vec!["other"],
                vec!["resumed"],
                vec!["d"]
            ]
        );
        let singles = group(launches, 1);
        assert_eq!(singles.len(), 6);
    }
}
