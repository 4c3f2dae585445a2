//! The fine-tuning goals of a study with arms `preset`, `paper` and `none` (docs/training.md,
//! "Fine-tuning options"), each measured on the means over seeds and stated with its margin, so
//! that a goal is judged on every snapshot the study has, never on chosen ones:
//!
//! 1. *keeps the start*: no snapshot of `preset` more than 1 point below its step-0 gain;
//! 2. *above the untrained agent*: `preset` at or above `none` at every snapshot both have;
//! 3. *passes the LUT*: `preset`'s last snapshot at or above the LUT's mean on the same cases;
//! 4. *bounded critics*: TD loss and |mean Q| at the last snapshot within 3× their values at
//!    20,000 steps (the snapshot nearest to it);
//! 5. *more training energy*: `preset`'s cumulative training reward above `paper`'s and `none`'s
//!    at every snapshot.

use std::fmt::Write;

use super::data::StudyData;
use super::labels::step_label;
use super::summary::{critic_cells, energy_cells, group_cells, GroupCell};

/// The arm the goals are about, and the two it is compared with.
pub const PRESET_ARM: &str = "preset";
const PAPER_ARM: &str = "paper";
const NONE_ARM: &str = "none";

/// Where the critics' growth is measured from.
const CRITIC_REFERENCE_STEP: u64 = 20_000;
/// How much the critics may grow from there.
const CRITIC_GROWTH_LIMIT: f64 = 3.0;

/// One goal, measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    /// What it asks.
    pub name: &'static str,
    /// What was measured, in words and numbers.
    pub measured: String,
    /// How far above (positive) or below (negative) the bar, in the goal's unit.
    pub margin: f64,
    /// The margin's unit.
    pub unit: &'static str,
}

impl Goal {
    /// Whether it is met.
    pub fn met(&self) -> bool {
        self.margin >= 0.0
    }
}

/// The mean over seeds of `arm`'s cells, by step (every level of the arm together: the goals'
/// studies have one).
fn of_arm(cells: &[GroupCell], arm: &str) -> Vec<(u64, f64)> {
    cells
        .iter()
        .filter(|c| c.group.arm == arm)
        .map(|c| (c.step, c.mean))
        .collect()
}

/// The smallest `a − b` over the steps both have, with its step.
fn min_difference(a: &[(u64, f64)], b: &[(u64, f64)]) -> Option<(u64, f64)> {
    a.iter()
        .filter_map(|(step, x)| {
            let y = b.iter().find(|(s, _)| s == step)?.1;
            Some((*step, x - y))
        })
        .min_by(|p, q| p.1.total_cmp(&q.1))
}

/// The goals, measured; empty unless the study has the three arms.
pub fn measure(data: &StudyData) -> Vec<Goal> {
    let arms: Vec<String> = data.groups().into_iter().map(|g| g.arm).collect();
    if ![PRESET_ARM, PAPER_ARM, NONE_ARM]
        .iter()
        .all(|a| arms.iter().any(|x| x == a))
    {
        return Vec::new();
    }
    let gains = group_cells(data);
    let preset = of_arm(&gains, PRESET_ARM);
    let mut goals = Vec::new();
    if let Some(&(_, start)) = preset.iter().find(|(s, _)| *s == 0) {
        let later: Vec<(u64, f64)> = preset.iter().copied().filter(|(s, _)| *s > 0).collect();
        if let Some(&(step, low)) = later.iter().min_by(|p, q| p.1.total_cmp(&q.1)) {
            goals.push(Goal {
                name: "no snapshot more than 1 point below step 0",
                measured: format!(
                    "step 0 {start:+.2} %, lowest {low:+.2} % at {}",
                    step_label(step)
                ),
                margin: low - (start - 1.0),
                unit: "points",
            });
        }
    }
    if let Some((step, d)) = min_difference(&preset, &of_arm(&gains, NONE_ARM)) {
        goals.push(Goal {
            name: "at or above `none` at every snapshot",
            measured: format!("closest at {}: {d:+.2} points", step_label(step)),
            margin: d,
            unit: "points",
        });
    }
    if let (Some(&(step, last)), Some(lut)) = (preset.last(), data.reference_mean("lut")) {
        goals.push(Goal {
            name: "at or above the LUT by the last snapshot",
            measured: format!("{last:+.2} % at {} against {lut:+.2} %", step_label(step)),
            margin: last - lut,
            unit: "points",
        });
    }
    goals.extend(critic_goal(data));
    let energy = energy_cells(data);
    let preset_energy = of_arm(&energy, PRESET_ARM);
    let closest = [PAPER_ARM, NONE_ARM]
        .iter()
        .filter_map(|arm| {
            min_difference(&preset_energy, &of_arm(&energy, arm)).map(|(s, d)| (*arm, s, d))
        })
        .min_by(|p, q| p.2.total_cmp(&q.2));
    if let Some((arm, step, d)) = closest {
        goals.push(Goal {
            name: "training energy above `paper` and `none` at every snapshot",
            measured: format!("closest: `{arm}` at {}, {d:+.2} points", step_label(step)),
            margin: d,
            unit: "points",
        });
    }
    goals
}

/// Goal 4: the larger of the TD loss's and |mean Q|'s growth from 20k to the last snapshot,
/// against the limit (margin = limit − growth).
fn critic_goal(data: &StudyData) -> Option<Goal> {
    let (td, q) = critic_cells(data);
    let (td, q) = (of_arm(&td, PRESET_ARM), of_arm(&q, PRESET_ARM));
    let reference = td
        .iter()
        .map(|(s, _)| *s)
        .min_by_key(|s| s.abs_diff(CRITIC_REFERENCE_STEP))?;
    let &(last, td_last) = td.last()?;
    if last <= reference {
        return None;
    }
    let at =
        |values: &[(u64, f64)], step: u64| values.iter().find(|(s, _)| *s == step).map(|v| v.1);
    let td_ref = at(&td, reference)?;
    let (q_ref, q_last) = (at(&q, reference)?.abs(), at(&q, last)?.abs());
    let growth = |from: f64, to: f64| if from > 0.0 { to / from } else { f64::INFINITY };
    let worst = growth(td_ref, td_last).max(growth(q_ref, q_last));
    Some(Goal {
        name: "critics bounded: TD loss and |mean Q| at the end within 3× their values at 20k",
        measured: format!(
            "TD loss {td_ref:.3} → {td_last:.3}, |mean Q| {q_ref:.1} → {q_last:.1} ({} → {})",
            step_label(reference),
            step_label(last)
        ),
        margin: CRITIC_GROWTH_LIMIT - worst,
        unit: "× (limit − growth)",
    })
}

/// The section's markdown; empty when the study lacks the arms.
pub fn section(data: &StudyData) -> String {
    let goals = measure(data);
    if goals.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "\n## Goals of the preset\n\nMeasured on the means over seeds at every snapshot the \
         study has (docs/training.md, \"Fine-tuning options\").\n\n\
         | goal | measured | margin | met |\n|---|---|---|---|\n",
    );
    for g in &goals {
        let _ = writeln!(
            md,
            "| {} | {} | {:+.2} {} | {} |",
            g.name,
            g.measured,
            g.margin,
            g.unit,
            if g.met() { "yes" } else { "no" }
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::config::RunConfig;
    use crate::records::metrics_csv::MetricsRow;
    use crate::records::training_csv::TrainingRow;

    /// A run folder of `arm` with the policy's gains at steps 0, 20k and 50k, its critics'
    /// `(TD loss, mean Q)` and its cumulative training reward at 20k and 50k, and the LUT's
    /// gain at step 0 when given.
    fn write_run(
        study: &std::path::Path,
        (arm, level): (&str, u64),
        gains: [f64; 3],
        critics: [(f64, f64); 2],
        energy: [f64; 2],
        lut: Option<f64>,
    ) {
        let mut config = RunConfig::quick();
        config.name = format!("{arm}-{level}-s1");
        config.arm = arm.into();
        config.seed = 1;
        config.schedule.demo_episodes = level;
        config.schedule.total_env_steps = 50_000;
        config.schedule.snapshot_steps = vec![0, 20_000, 50_000];
        let dir = study.join(&config.name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("config.toml"), config.to_toml_string()).unwrap();
        let mut eval = String::from(
            "snapshot_step,controller,policy_version,case_index,ws_ms,wd_deg,box_id,steps,\
             gain_pct,mean_farm_power_w,mean_baseline_power_w\n",
        );
        let row = |step: u64, controller: &str, gain: f64| {
            format!("{step},{controller},1,0,8,270,eval:0,360,{gain},1,1\n")
        };
        for (step, gain) in [0, 20_000, 50_000].into_iter().zip(gains) {
            eval.push_str(&row(step, "policy", gain));
        }
        if let Some(lut) = lut {
            eval.push_str(&row(0, "lut", lut));
        }
        std::fs::write(dir.join("eval.csv"), eval).unwrap();
        let mut metrics = csv::Writer::from_path(dir.join("metrics.csv")).unwrap();
        let mut training = csv::Writer::from_path(dir.join("training.csv")).unwrap();
        for ((env_steps, (td, q)), e) in [20_000, 50_000].into_iter().zip(critics).zip(energy) {
            metrics
                .serialize(MetricsRow {
                    env_steps,
                    losses_critic: td,
                    charts_q_mean: q,
                    ..MetricsRow::default()
                })
                .unwrap();
            training
                .serialize(TrainingRow {
                    env_steps,
                    cumulative_mean_reward: e,
                    ..TrainingRow::default()
                })
                .unwrap();
        }
        metrics.flush().unwrap();
        training.flush().unwrap();
    }

    #[test]
    fn each_goal_is_measured_with_its_margin_over_every_snapshot() {
        let study = tempfile::tempdir().unwrap();
        let dir = study.path();
        let critics = [(0.1, 2.0), (0.2, 7.0)];
        write_run(
            dir,
            ("preset", 50),
            [-4.0, -4.5, 6.5],
            critics,
            [-0.01, 0.02],
            None,
        );
        let paper = [-4.0, -20.0, 3.0];
        write_run(dir, ("paper", 50), paper, critics, [-0.1, 0.0], Some(5.8));
        write_run(
            dir,
            ("none", 0),
            [-19.0, -1.0, 3.5],
            critics,
            [-0.08, 0.01],
            None,
        );
        let data = StudyData::load(dir).unwrap();
        let margins: Vec<(bool, f64)> = measure(&data)
            .iter()
            .map(|g| (g.met(), (g.margin * 1e6).round() / 1e6))
            .collect();
        assert_eq!(
            margins,
            [
                (true, 0.5),
                (false, -3.5),
                (true, 0.7),
                (false, -0.5),
                (true, 1.0)
            ],
            "start kept by 0.5; below none at 20k by 3.5; LUT passed by 0.7; |Q| grew 3.5×; \
             energy closest to none's at 50k"
        );
        let text = section(&data);
        assert!(
            text.contains("| no |") && text.contains("closest at 20k"),
            "{text}"
        );
        std::fs::remove_dir_all(dir.join("none-0-s1")).unwrap();
        assert!(measure(&StudyData::load(dir).unwrap()).is_empty());
    }

    #[test]
    fn the_closest_difference_is_taken_over_shared_steps_only() {
        let a = [(0, 1.0), (10, -2.0), (20, 3.0)];
        let b = [(0, 0.5), (20, 4.0), (30, -9.0)];
        assert_eq!(min_difference(&a, &b), Some((20, -1.0)));
        assert_eq!(min_difference(&a, &[]), None);
    }
}
