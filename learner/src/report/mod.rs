//! `learner report DIR [--out OUT]`: the report of a study folder (or of one run folder), drawn
//! from stored results only (`eval.csv` and the rounds' series files).
//!
//! * [`data`]: loading the runs; [`summary`]: `summary.csv` and the group × snapshot table;
//! * [`milestones`]: each group's start, dip, steps to the LUT and last gain;
//! * [`markdown`]: `report.md`; [`figures`]: the PNGs;
//! * [`whole_grid`]: the snapshots evaluated on every case; [`goals`]: the fine-tuning goals;
//! * [`labels`]: names of levels and steps; [`stats`]: mean and standard deviation.
//!
//! Written: `summary.csv`, `report.md`, `heatmap.png`, `boxplots.png`, `learning_curves.png`
//! (and `learning_curves_selected.png` with the arms `[study.report] curve_arms` names),
//! `training_energy.png` (when the runs wrote `training.csv`), `whole_grid.png` (when a round
//! covered the whole grid),
//! `case_timeseries.png`, `case_mean_std.png` and `flow.png`. Text written by hand below
//! [`KEPT_MARKER`] in an existing `report.md` survives a new report.

pub mod data;
pub mod figures;
pub mod goals;
pub mod labels;
pub mod markdown;
pub mod milestones;
pub mod stats;
pub mod summary;
pub mod whole_grid;

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::records::series::{EpisodeSeries, RoundSeries};
use data::{RunData, StudyData};
use figures::case::{sac_title, CaseChoice};

/// Arguments of `learner report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// A study folder (`runs/<name>`) or a run folder.
    pub dir: PathBuf,
    /// Where to write the report (default: DIR).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs `learner report`.
pub fn run(args: &ReportArgs) -> anyhow::Result<()> {
    let out = args.out.clone().unwrap_or_else(|| args.dir.clone());
    let written = write_report(&args.dir, &out)?;
    println!("report written to {}", written.display());
    Ok(())
}

/// The figure files, in the order `report.md` lists them.
pub const FIGURES: [&str; 9] = [
    "heatmap.png",
    "learning_curves.png",
    SELECTED_CURVES,
    TRAINING_ENERGY,
    WHOLE_GRID,
    "boxplots.png",
    "case_timeseries.png",
    "case_mean_std.png",
    "flow.png",
];

/// The learning curves of the arms `[study.report] curve_arms` names (drawn only then).
pub const SELECTED_CURVES: &str = "learning_curves_selected.png";

/// Gains per wind speed and direction on the whole grid (drawn when a round covered it).
pub const WHOLE_GRID: &str = "whole_grid.png";

/// The training energy of every group per snapshot (drawn when the runs wrote `training.csv`).
pub const TRAINING_ENERGY: &str = "training_energy.png";

/// The figures drawn from the per-step series of evaluation episodes, which a run folder kept
/// with its results only (`eval.csv` without `evaluation/`) does not have.
const CASE_FIGURES: [&str; 3] = ["case_timeseries.png", "case_mean_std.png", "flow.png"];

/// Writes the report of `dir` into `out`; returns the path of `report.md`.
pub fn write_report(dir: &Path, out: &Path) -> anyhow::Result<PathBuf> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let data = StudyData::load(dir)?;
    let cells = summary::group_cells(&data);
    anyhow::ensure!(
        !cells.is_empty(),
        "{}: no policy evaluation rounds to report",
        dir.display()
    );
    summary::write_summary(&out.join("summary.csv"), &summary::summary_rows(&data))?;
    let groups = data.groups();
    let steps = data.snapshots();
    let lut = data.reference_mean("lut");
    figures::heatmap::draw(&out.join("heatmap.png"), &groups, &steps, &cells, lut)?;
    let references: Vec<(String, f64)> = ["lut", "greedy"]
        .iter()
        .filter_map(|n| data.reference_mean(n).map(|m| (n.to_string(), m)))
        .collect();
    let styled: Vec<(usize, data::Group)> = groups.iter().cloned().enumerate().collect();
    let gain = &figures::curves::GAIN;
    figures::curves::draw(
        &out.join("learning_curves.png"),
        gain,
        &styled,
        &cells,
        &references,
    )?;
    let energy = summary::energy_cells(&data);
    if !energy.is_empty() {
        let texts = &figures::curves::TRAINING_ENERGY;
        figures::curves::draw(&out.join(TRAINING_ENERGY), texts, &styled, &energy, &[])?;
    }
    let selected: Vec<(usize, data::Group)> = styled
        .into_iter()
        .filter(|(_, g)| data.report.curve_arms.contains(&g.arm))
        .collect();
    if !selected.is_empty() {
        let path = out.join(SELECTED_CURVES);
        figures::curves::draw(&path, gain, &selected, &cells, &references)?;
    }
    let grid_panels = figures::case_grid::panels(&data);
    if !grid_panels.is_empty() {
        figures::case_grid::draw(&out.join(WHOLE_GRID), &grid_panels)?;
    }
    figures::boxplots::draw(&out.join("boxplots.png"), &data, &boxplot_steps(&data))?;
    let case_drawn = case_figures(&data, out)?;
    let figures: Vec<&str> = FIGURES
        .into_iter()
        .filter(|f| case_drawn || !CASE_FIGURES.contains(f))
        .filter(|f| !selected.is_empty() || *f != SELECTED_CURVES)
        .filter(|f| !energy.is_empty() || *f != TRAINING_ENERGY)
        .filter(|f| !grid_panels.is_empty() || *f != WHOLE_GRID)
        .collect();
    let wall_s = crate::study::attempts::read_attempts(&dir.join("study_runs.csv"))?
        .iter()
        .map(|a| a.wall_s)
        .reduce(|a, b| a + b);
    let path = out.join("report.md");
    let previous = std::fs::read_to_string(&path).ok();
    let md = with_kept_section(
        markdown::render(&data, &cells, wall_s, &figures),
        previous.as_deref(),
    );
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))?;
    for f in figures {
        figures::check_written(&out.join(f))?;
    }
    Ok(path)
}

/// The line after which a `report.md` holds text written by hand (an analysis, a comparison with
/// the paper), which `learner report` keeps when it writes the file again.
pub const KEPT_MARKER: &str = "<!-- written by hand: learner report keeps everything below -->";

/// `generated`, followed by what `previous` (the old `report.md`) holds from [`KEPT_MARKER`] on.
pub fn with_kept_section(generated: String, previous: Option<&str>) -> String {
    match previous.and_then(|old| old.find(KEPT_MARKER).map(|at| &old[at..])) {
        Some(kept) => format!("{}\n\n{kept}", generated.trim_end()),
        None => generated,
    }
}

/// The snapshots of the box plots: the configured ones (nearest evaluated), else the first,
/// middle and last.
fn boxplot_steps(data: &StudyData) -> Vec<u64> {
    let steps = data.snapshots();
    let mut chosen: Vec<u64> = if data.report.boxplot_steps.is_empty() {
        [0, steps.len() / 2, steps.len().saturating_sub(1)]
            .iter()
            .filter_map(|i| steps.get(*i).copied())
            .collect()
    } else {
        data.report
            .boxplot_steps
            .iter()
            .filter_map(|s| data.nearest_snapshot(*s))
            .collect()
    };
    chosen.dedup();
    chosen
}

/// Of the runs that kept the series of their last snapshot's round, the one whose policy has the
/// highest mean gain there, with that snapshot (runs kept with their results only,
/// `scripts/keep-results.sh`, cannot draw a case).
fn best_run(data: &StudyData) -> Option<(&RunData, u64)> {
    data.runs
        .iter()
        .filter_map(|run| {
            let last = run
                .last_snapshot()
                .filter(|&s| run.has_series("policy", s))?;
            let gains: Vec<f64> = run.policy_rows(last).map(|r| r.gain_pct).collect();
            stats::mean_std(&gains).map(|(m, _)| (run, last, m))
        })
        .max_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(run, last, _)| (run, last))
}

fn take_episode(round: &RoundSeries, controller: &str, case: u32) -> Option<EpisodeSeries> {
    round
        .episodes
        .iter()
        .find(|e| e.meta.controller == controller && e.meta.case_index == case && e.meta.steps > 0)
        .cloned()
}

/// `case_timeseries.png`, `case_mean_std.png` and `flow.png`, from the best run that kept its
/// series ([`best_run`]); `false` (nothing drawn) when no run did.
fn case_figures(data: &StudyData, out: &Path) -> anyhow::Result<bool> {
    let Some((run, step)) = best_run(data) else {
        tracing::warn!(
            "no run kept the series of its last evaluation round; the case figures are left out"
        );
        return Ok(false);
    };
    let rows: Vec<_> = run.policy_rows(step).collect();
    let choice = &data.report;
    let nearest = |value: f64, key: fn(&data::EvalRow) -> f64| {
        rows.iter()
            .map(|r| key(r))
            .min_by(|a, b| (a - value).abs().total_cmp(&(b - value).abs()))
    };
    let ws = nearest(choice.case_ws_ms, |r| r.ws_ms).context("no evaluation rows")?;
    let wd = nearest(choice.case_wd_deg, |r| r.wd_deg).context("no evaluation rows")?;
    let in_case = |r: &&&data::EvalRow| r.ws_ms == ws && r.wd_deg == wd;
    let wanted_box = format!("eval:{}", choice.case_box);
    let case_row = rows
        .iter()
        .filter(in_case)
        .find(|r| r.box_id == wanted_box)
        .or_else(|| rows.iter().find(in_case))
        .context("the case is not in the grid")?;
    let round = run.series("policy", step)?;
    let references = data.references();
    let reference_round = |name: &str| -> anyhow::Result<Option<RoundSeries>> {
        match references.iter().find(|(n, _, _)| n == name) {
            Some((_, r, rows)) if r.has_series(name, rows[0].nominal_step) => {
                r.series(name, rows[0].nominal_step).map(Some)
            }
            _ => Ok(None),
        }
    };
    let lut_round = reference_round("lut")?;
    let greedy_round = reference_round("greedy")?;
    let sac = take_episode(&round, "policy", case_row.case_index)
        .context("the case's policy episode has no stored series")?;
    let lut = lut_round
        .as_ref()
        .and_then(|r| take_episode(r, "lut", case_row.case_index));
    let greedy = greedy_round
        .as_ref()
        .and_then(|r| take_episode(r, "greedy", case_row.case_index));
    let case = CaseChoice {
        case: format!("U = {ws} m/s, wd = {wd}°, box {}", case_row.box_id),
        sac: sac_title(&run.name, step),
        dt_env_s: round.dt_env_s,
        turbines: round.turbines,
    };
    figures::case::draw_timeseries(
        &out.join("case_timeseries.png"),
        &case,
        &sac,
        lut.as_ref(),
        greedy.as_ref(),
    )?;

    // Mean ± std at (ws, wd) over every box, SAC over the seeds of the chosen run's group, each
    // at its last snapshot.
    let cases: Vec<u32> = rows.iter().filter(in_case).map(|r| r.case_index).collect();
    let mut sac_all = Vec::new();
    let group = run.group();
    for other in data.runs_of(&group) {
        let Some(last) = other
            .last_snapshot()
            .filter(|&s| other.has_series("policy", s))
        else {
            continue;
        };
        let round = other.series("policy", last)?;
        sac_all.extend(
            cases
                .iter()
                .filter_map(|c| take_episode(&round, "policy", *c)),
        );
    }
    let lut_all: Vec<EpisodeSeries> = lut_round
        .iter()
        .flat_map(|r| cases.iter().filter_map(|c| take_episode(r, "lut", *c)))
        .collect();
    let mean_case = CaseChoice {
        case: format!("U = {ws} m/s, wd = {wd}°"),
        sac: format!("{} after {} steps", group.label(), labels::step_label(step)),
        ..case.clone()
    };
    figures::case::draw_mean_std(
        &out.join("case_mean_std.png"),
        &mean_case,
        &sac_all.iter().collect::<Vec<_>>(),
        &lut_all.iter().collect::<Vec<_>>(),
    )?;
    let box_cache = run.dir.parent().unwrap_or(&run.dir).join("box-cache");
    let scratch = std::env::temp_dir().join(format!("windfarm-flow-replay-{}", std::process::id()));
    let drawn = figures::flow::draw(
        &out.join("flow.png"),
        &run.config,
        &sac,
        choice.flow_time_s,
        &box_cache,
        &scratch,
    );
    let _ = std::fs::remove_dir_all(&scratch);
    drawn.map(|()| true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_report_keeps_the_hand_written_section_of_the_old_one() {
        let generated = "# Study\n\ntable v2\n".to_string();
        assert_eq!(with_kept_section(generated.clone(), None), generated);
        let no_marker = "# Study\n\ntable v1\n";
        assert_eq!(
            with_kept_section(generated.clone(), Some(no_marker)),
            generated
        );
        let old = format!("# Study\n\ntable v1\n\n{KEPT_MARKER}\n\n## Analysis\n\nby hand\n");
        let new = with_kept_section(generated.clone(), Some(&old));
        assert_eq!(
            new,
            format!("# Study\n\ntable v2\n\n{KEPT_MARKER}\n\n## Analysis\n\nby hand\n")
        );
        assert_eq!(
            with_kept_section(generated, Some(&new)),
            new,
            "the same report again"
        );
    }
}
