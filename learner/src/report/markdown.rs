//! `report.md`: the heatmap's table, each group's milestones (start, dip, steps to the LUT, last
//! gain), the reference means, the study's shape (groups, seeds, steps, wall time, config hash),
//! the paper's figures next to this study's, and the figure files.

use std::fmt::Write;

use super::data::StudyData;
use super::labels::step_label;
use super::milestones::{milestones, OverSeeds};
use super::summary::GroupCell;

/// The paper's headline figures (mean gain over Greedy on the 168-case grid), for comparison.
const PAPER: [(&str, &str); 4] = [
    ("untrained SAC (None) at step 0", "≈ −12 %"),
    ("pretrained SAC (Small–Large) at step 0", "≈ 0 %"),
    ("every level at 250,000 steps", "≈ 4 %"),
    ("PyWake LUT", "5.96 %"),
];

/// The markdown text of the report.
pub fn render(
    data: &StudyData,
    cells: &[GroupCell],
    wall_s: Option<f64>,
    figures: &[&str],
) -> String {
    let mut md = String::new();
    let steps = data.snapshots();
    let _ = writeln!(md, "# Study `{}`\n", data.name);
    let _ = writeln!(
        md,
        "Mean farm power gain (%) over the zero-yaw Greedy farm in identical inflow, averaged over the \
         evaluation grid; each cell is the mean over seeds ± their standard deviation (the mean \
         alone where a group has one seed).\n"
    );
    group_table(&mut md, data, cells);
    let mean_action = super::summary::mean_action_cells(data);
    if !mean_action.is_empty() {
        md.push_str(
            "\nThe same policies with their mean action (`schedule.mean_action_evaluation`: \
             what a farm would run), same rounds and inflow:\n\n",
        );
        group_table(&mut md, data, &mean_action);
    }
    let groups = data.groups();
    milestone_table(&mut md, data, cells);
    critic_table(&mut md, data);
    md.push_str("\nReference controllers (evaluated once, in the inflow every run shares):\n\n");
    for (name, run, rows) in data.references() {
        let gains: Vec<f64> = rows.iter().map(|r| r.gain_pct).collect();
        if let Some((mean, std)) = super::stats::mean_std(&gains) {
            let _ = writeln!(
                md,
                "* {}: {mean:+.2} % (std over cases {std:.2}, {} cases, run `{}`)",
                name.to_uppercase(),
                gains.len(),
                run.name
            );
        }
    }
    md.push_str(&super::goals::section(data));
    md.push_str(&super::whole_grid::section(data));
    let first = &data.runs[0].config;
    let cases: std::collections::BTreeSet<u32> =
        data.runs[0].rows.iter().map(|r| r.case_index).collect();
    let seeds: Vec<String> = data.seeds().iter().map(u64::to_string).collect();
    let _ = writeln!(md, "\n## Set-up\n");
    let finished = data.runs.iter().filter(|r| r.is_finished()).count();
    let still_training = data.runs.len() - finished;
    md.push_str(&run_count_line(data.runs.len(), groups.len(), seeds.len()));
    if still_training > 0 {
        let _ = write!(
            md,
            "; {finished} finished, {still_training} not yet (their rows stop at their last snapshot)"
        );
    }
    md.push('\n');
    let _ = writeln!(md, "* seeds: {}", seeds.join(", "));
    let snapshots = if first.schedule.snapshot_steps.is_empty() {
        format!("every {} steps", first.schedule.snapshot_interval_steps)
    } else {
        let listed: Vec<String> = first
            .schedule
            .snapshot_steps
            .iter()
            .map(u64::to_string)
            .collect();
        format!("at steps {}", listed.join(", "))
    };
    let _ = writeln!(
        md,
        "* online steps per run: {}, snapshots {snapshots}",
        first.schedule.total_env_steps
    );
    let _ = writeln!(
        md,
        "* evaluation: {} cases per round, {} s episodes, {} policy actions",
        cases.len(),
        first.env.timing.evaluation_duration_s,
        if first.schedule.stochastic_evaluation {
            "sampled"
        } else {
            "mean"
        }
    );
    let _ = writeln!(
        md,
        "* box libraries: seed {} ({} training, {} evaluation boxes of {:?} points)",
        first.env.boxes.seed,
        first.env.boxes.training,
        first.env.boxes.evaluation,
        first.env.boxes.grid_points
    );
    match wall_s {
        Some(s) => {
            let _ = writeln!(md, "* wall time of all runs' attempts: {:.1} min (sum over runs; parallel runs overlap)", s / 60.0);
        }
        None => md.push_str("* wall time: not recorded (no study_runs.csv)\n"),
    }
    let _ = writeln!(
        md,
        "* config hash (FNV-1a of the config file): `{}`",
        data.config_hash
    );

    md.push_str("\n## Against the paper\n\n| figure | paper | this study |\n|---|---|---|\n");
    let at = |level_pred: &dyn Fn(u64) -> bool, step: u64| -> String {
        let values: Vec<f64> = cells
            .iter()
            .filter(|c| level_pred(c.group.level) && c.step == step)
            .map(|c| c.mean)
            .collect();
        super::stats::mean_std(&values)
            .map_or("not evaluated".into(), |(m, _)| format!("{m:+.2} %"))
    };
    let last = steps.last().copied().unwrap_or(0);
    let mid = data.nearest_snapshot(250_000).unwrap_or(0);
    let ours = [
        at(&|l| l == 0, 0),
        at(&|l| l > 0, 0),
        format!("{} (at {} steps)", at(&|_| true, mid), step_label(mid)),
        data.reference_mean("lut")
            .map_or("not evaluated".into(), |m| format!("{m:+.2} %")),
    ];
    for ((what, paper), ours) in PAPER.iter().zip(ours) {
        let _ = writeln!(md, "| {what} | {paper} | {ours} |");
    }
    if data.has_arms() {
        md.push_str(
            "\nWith arms, each row averages every arm of the levels it names; the tables above \
             compare the arms.\n",
        );
    }
    let _ = writeln!(
        md,
        "\nLast snapshot: {} steps (the paper trains 1,000,000).",
        step_label(last)
    );
    md.push_str("\n## Figures\n\n");
    for f in figures {
        let _ = writeln!(md, "![{f}]({f})");
    }
    md
}

/// The group × snapshot table of `cells` (mean ± std over seeds).
fn group_table(md: &mut String, data: &StudyData, cells: &[GroupCell]) {
    let steps = data.snapshots();
    let _ = write!(md, "| group |");
    for s in &steps {
        let _ = write!(md, " {} |", step_label(*s));
    }
    let _ = write!(md, "\n|---|");
    md.push_str(&"---|".repeat(steps.len()));
    md.push('\n');
    for group in &data.groups() {
        let _ = write!(md, "| {} |", group.label());
        for s in &steps {
            match cells.iter().find(|c| c.group == *group && c.step == *s) {
                Some(c) => {
                    let _ = write!(
                        md,
                        " {} |",
                        mean_and_spread(c.mean, c.std, c.per_seed.len())
                    );
                }
                None => md.push_str(" n/a |"),
            }
        }
        md.push('\n');
    }
}

fn over_seeds(value: Option<OverSeeds>) -> String {
    value.map_or("n/a".into(), |v| mean_and_spread(v.mean, v.std, v.seeds))
}

/// "mean ± std" over several seeds; the mean alone over one, whose spread is unknown, not 0.
fn mean_and_spread(mean: f64, std: f64, seeds: usize) -> String {
    if seeds > 1 {
        format!("{mean:+.2} ± {std:.2}")
    } else {
        format!("{mean:+.2}")
    }
}

/// Per group: the gain at step 0, the lowest gain after it, the steps to the LUT's mean and the
/// last gain, each over seeds.
/// The critics at each snapshot, per group: TD loss / mean Q (means over seeds), when the runs
/// logged `metrics.csv`.
fn critic_table(md: &mut String, data: &StudyData) {
    let (td, q) = super::summary::critic_cells(data);
    if td.is_empty() {
        return;
    }
    let steps: Vec<u64> = data
        .snapshots()
        .into_iter()
        .filter(|s| td.iter().any(|c| c.step == *s))
        .collect();
    md.push_str(
        "\nThe critics as each snapshot's policy met them: TD loss / mean Q of the last `metrics.csv` \
         row up to the snapshot, means over seeds (a critic that drifts marks a failed arm even \
         while its gains look fine).\n\n| group |",
    );
    for s in &steps {
        let _ = write!(md, " {} |", step_label(*s));
    }
    let _ = write!(md, "\n|---|");
    md.push_str(&"---|".repeat(steps.len()));
    md.push('\n');
    for group in data.groups() {
        let _ = write!(md, "| {} |", group.label());
        for s in &steps {
            let find = |cells: &[GroupCell]| {
                cells
                    .iter()
                    .find(|c| c.group == group && c.step == *s)
                    .map(|c| c.mean)
            };
            match (find(&td), find(&q)) {
                (Some(td), Some(q)) => {
                    let _ = write!(md, " {td:.3} / {q:+.1} |");
                }
                _ => md.push_str(" n/a |"),
            }
        }
        md.push('\n');
    }
}

fn milestone_table(md: &mut String, data: &StudyData, cells: &[GroupCell]) {
    let lut = data.reference_mean("lut");
    let _ = writeln!(
        md,
        "\nPer group, over seeds: the gain at step 0, the lowest gain after it (the dip), the first \
         snapshot at or above the LUT's mean{} (each seed's, and their mean when every seed got \
         there), and the gain at the last snapshot every seed evaluated.\n",
        lut.map_or(" (not evaluated)".into(), |m| format!(" ({m:+.2} %)"))
    );
    md.push_str("| group | seeds | step 0 | dip | reaches the LUT at | last | at step |\n");
    md.push_str("|---|---|---|---|---|---|---|\n");
    for m in milestones(&data.groups(), cells, lut) {
        let reached: Vec<String> = m
            .lut_steps
            .iter()
            .map(|s| s.map_or("never".into(), step_label))
            .collect();
        let lut_cell = match (m.lut_step_mean(), reached.is_empty()) {
            (_, true) => "n/a".to_string(),
            (Some(mean), false) => format!(
                "{} (mean {})",
                reached.join(", "),
                step_label(mean.mean.round() as u64)
            ),
            (None, false) => reached.join(", "),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {lut_cell} | {} | {} |",
            m.group.label(),
            m.seeds,
            over_seeds(m.start),
            over_seeds(m.dip),
            over_seeds(m.last),
            m.last_step.map_or("n/a".into(), step_label)
        );
    }
}

/// The Set-up line that counts the runs: "runs: N (G groups × S seeds)" when every group has
/// every seed, else how many of that grid's runs the folder holds.
fn run_count_line(runs: usize, groups: usize, seeds: usize) -> String {
    let grid = groups * seeds;
    let shape = format!("{} × {}", counted(groups, "group"), counted(seeds, "seed"));
    if runs == grid {
        format!("* runs: {runs} ({shape})")
    } else {
        format!("* runs: {runs} of the {grid} that {shape} make (some groups lack a seed)")
    }
}

/// "1 seed", "3 seeds".
fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("{n} {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_run_count_says_when_some_groups_lack_a_seed() {
        assert_eq!(
            run_count_line(36, 12, 3),
            "* runs: 36 (12 groups × 3 seeds)"
        );
        assert_eq!(run_count_line(3, 3, 1), "* runs: 3 (3 groups × 1 seed)");
        let partial = run_count_line(33, 12, 3);
        assert!(partial.starts_with("* runs: 33 of the 36 "), "{partial}");
        assert!(partial.contains("lack a seed"), "{partial}");
    }

    #[test]
    fn one_seed_shows_its_mean_without_a_spread() {
        assert_eq!(mean_and_spread(2.0, 0.5, 3), "+2.00 ± 0.50");
        assert_eq!(mean_and_spread(-11.82, 0.0, 1), "-11.82");
    }
}
