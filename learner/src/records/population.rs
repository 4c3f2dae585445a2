//! Which runs can train as one population (`learner train --population`, `learner study
//! --population`): runs that differ only in what is their own (name, seed, study arm label and
//! number of demonstration episodes), so that one update plan, one environment and one schedule
//! serve them all (docs/training.md, "Populations").

use crate::records::config::{RunConfig, ScheduleConfig};

/// The settings a population's runs must share: `config` without its own parts.
pub fn shared_settings(config: &RunConfig) -> RunConfig {
    let mut shared = config.clone();
    shared.name = String::new();
    shared.seed = 0;
    shared.arm = String::new();
    shared.schedule = ScheduleConfig {
        demo_episodes: u64::from(
            needs_demos_in_every_member(config) && config.schedule.demo_episodes > 0,
        ),
        reference_controllers: Vec::new(),
        ..config.schedule.clone()
    };
    shared
}

/// Whether the fine-tuning options make demonstrations a shared property: the population's one
/// update plan adds a cloning term to every member or to none, and critic TD updates on the
/// demonstrations step the critics' optimiser, whose step count the members share.
fn needs_demos_in_every_member(config: &RunConfig) -> bool {
    let f = config.finetune.resolve();
    f.bc_weight > 0.0 || f.bc_floor > 0.0 || (!f.is_paper() && f.critic_td_updates > 0)
}

/// Checks that `configs` can train as one population; the error names the two runs and the
/// first table they disagree on.
pub fn check(configs: &[RunConfig]) -> anyhow::Result<()> {
    let Some(first) = configs.first() else {
        anyhow::bail!("a population needs at least one run");
    };
    let reference = shared_settings(first);
    for config in &configs[1..] {
        let shared = shared_settings(config);
        if shared == reference {
            continue;
        }
        let differing = [
            ("env", shared.env != reference.env),
            ("sac", shared.sac != reference.sac),
            ("pretrain", shared.pretrain != reference.pretrain),
            ("finetune", shared.finetune != reference.finetune),
            ("replay", shared.replay != reference.replay),
            (
                "rate_limiter",
                shared.rate_limiter != reference.rate_limiter,
            ),
            ("schedule", shared.schedule != reference.schedule),
            ("service", shared.service != reference.service),
        ]
        .into_iter()
        .find(|(_, differs)| *differs)
        .map_or("settings", |(table, _)| table);
        anyhow::bail!(
            "runs `{}` and `{}` cannot train as one population: they differ in `[{differing}]` \
             (a population's runs share every setting but name, seed, arm, \
             schedule.demo_episodes and schedule.reference_controllers{})",
            first.name,
            config.name,
            if differing == "schedule" && needs_demos_in_every_member(first) {
                "; with a behaviour-cloning term or critic TD updates all or none need demonstrations"
            } else {
                ""
            }
        );
    }
    let mut names: Vec<&str> = configs.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    if let Some(pair) = names.windows(2).find(|w| w[0] == w[1]) {
        anyhow::bail!("run `{}` appears twice in the population", pair[0]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(name: &str, seed: u64, demos: u64) -> RunConfig {
        let mut config = RunConfig::quick();
        config.name = name.into();
        config.seed = seed;
        config.schedule.demo_episodes = demos;
        config
    }

    #[test]
    fn seeds_and_demonstration_levels_may_differ_but_not_settings() {
        let mut without_references = run("c", 3, 50);
        without_references.schedule.reference_controllers.clear();
        check(&[run("a", 1, 0), run("b", 2, 10), without_references]).unwrap();
        let mut other = run("b", 2, 10);
        other.sac.learning_rate *= 2.0;
        let err = check(&[run("a", 1, 0), other]).unwrap_err().to_string();
        assert!(
            err.contains("`a` and `b`") && err.contains("`[sac]`"),
            "{err}"
        );
        let err = check(&[run("a", 1, 0), run("a", 2, 0)])
            .unwrap_err()
            .to_string();
        assert!(err.contains("appears twice"), "{err}");
    }

    #[test]
    fn a_cloning_term_needs_demonstrations_in_all_members_or_none() {
        let with_term = |name: &str, demos: u64| {
            let mut config = run(name, 1, demos);
            config.finetune.bc_weight = Some(1.0);
            config
        };
        check(&[with_term("a", 10), with_term("b", 50)]).unwrap();
        let err = check(&[with_term("a", 10), with_term("b", 0)])
            .unwrap_err()
            .to_string();
        assert!(err.contains("all or none need demonstrations"), "{err}");
        let floor_only = |name: &str, demos: u64| {
            let mut config = run(name, 1, demos);
            config.finetune.bc_floor = Some(0.1);
            config
        };
        assert!(check(&[floor_only("a", 10), floor_only("b", 0)]).is_err());
        let td_only = |name: &str, demos: u64| {
            let mut config = run(name, 1, demos);
            config.finetune.critic_td_updates = Some(10);
            config
        };
        assert!(check(&[td_only("a", 10), td_only("b", 0)]).is_err());
    }
}
