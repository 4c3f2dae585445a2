//! The single-case figures, from the rounds' series files:
//!
//! * `case_timeseries.png` (the paper's first figure): on one case (wind speed, direction, box),
//!   the farm power gain over the Greedy farm of SAC, LUT and Greedy over time, and below it every
//!   turbine's yaw for SAC (solid) and LUT (dashed).
//! * `case_mean_std.png`: on the same wind speed and direction, the gain's mean ± std over seeds ×
//!   boxes for SAC and over boxes for the LUT, shaded green where SAC's mean beats the LUT's.
//!
//! SAC is the policy of the chosen run at its last snapshot ([`CaseChoice`]).

use std::path::Path;

use plotters::prelude::*;

use super::{
    draw_legend, padded_range, plot_error, FONT, GREEDY_COLOUR, LEVEL_COLOURS, LUT_COLOUR,
};
use crate::records::series::EpisodeSeries;
use crate::report::labels::step_label;

/// Whose episodes a case figure shows.
#[derive(Debug, Clone)]
pub struct CaseChoice {
    /// Title part naming the case, e.g. `U = 12 m/s, wd = 275°, box eval:0`.
    pub case: String,
    /// Title part naming the SAC run and snapshot.
    pub sac: String,
    /// Agent step length, s.
    pub dt_env_s: f64,
    /// Turbines per farm.
    pub turbines: usize,
}

fn times(steps: usize, dt: f64) -> impl Iterator<Item = f64> {
    (0..steps).map(move |k| (k + 1) as f64 * dt)
}

/// Draws `case_timeseries.png`: `sac`, `lut`, `greedy` are the three episodes of one case.
pub fn draw_timeseries(
    path: &Path,
    choice: &CaseChoice,
    sac: &EpisodeSeries,
    lut: Option<&EpisodeSeries>,
    greedy: Option<&EpisodeSeries>,
) -> anyhow::Result<()> {
    common::fonts::register_with_plotters()?;
    let err = |e| plot_error(path, e);
    let root = BitMapBackend::new(path, (1300, 850)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(&format!("{} — {}", choice.case, choice.sac), (FONT, 20))
        .map_err(err)?;
    let (top, bottom) = root.split_vertically(400);
    let dt = choice.dt_env_s;
    let t_end = sac.meta.steps as f64 * dt;
    let episodes: Vec<(&str, RGBColor, &EpisodeSeries)> = [
        Some(("SAC", LEVEL_COLOURS[0], sac)),
        lut.map(|e| ("LUT", LUT_COLOUR, e)),
        greedy.map(|e| ("Greedy", GREEDY_COLOUR, e)),
    ]
    .into_iter()
    .flatten()
    .collect();
    let gains: Vec<Vec<f64>> = episodes.iter().map(|(_, _, e)| e.gain_pct()).collect();
    let (lo, hi) = padded_range(gains.iter().flatten().copied(), 2.0);
    let mut chart = ChartBuilder::on(&top)
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .y_desc("farm power gain over Greedy (%)")
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    for ((name, colour, episode), gain) in episodes.iter().zip(&gains) {
        let mean = crate::report::stats::mean_std(gain).map_or(f64::NAN, |m| m.0);
        let points: Vec<(f64, f64)> = times(episode.meta.steps, dt)
            .zip(gain.iter().copied())
            .collect();
        let style = colour.stroke_width(2);
        let label = format!("{name} (mean {mean:+.2} %)");
        let drawn = match *name {
            "SAC" => chart.draw_series(LineSeries::new(points, style)),
            "LUT" => chart.draw_series(DashedLineSeries::new(points, 10, 5, style)),
            _ => chart.draw_series(DashedLineSeries::new(points, 3, 4, style)),
        };
        drawn
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight).map_err(err)?;

    let n = choice.turbines;
    let yaws = |e: &EpisodeSeries| (0..n).map(|i| e.turbine_yaw_deg(i, n)).collect::<Vec<_>>();
    let sac_yaw = yaws(sac);
    let lut_yaw = lut.map(yaws).unwrap_or_default();
    let (lo, hi) = padded_range(sac_yaw.iter().chain(&lut_yaw).flatten().copied(), 5.0);
    let mut chart = ChartBuilder::on(&bottom)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time since the first action (s)")
        .y_desc("yaw (deg)")
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    for (i, series) in sac_yaw.iter().enumerate() {
        let colour = LEVEL_COLOURS[(i + 1) % LEVEL_COLOURS.len()];
        let points: Vec<(f64, f64)> = times(series.len(), dt)
            .zip(series.iter().copied())
            .collect();
        chart
            .draw_series(LineSeries::new(points, colour.stroke_width(2)))
            .map_err(err)?
            .label(if lut.is_some() {
                format!("turbine {i}: SAC solid, LUT dashed")
            } else {
                format!("turbine {i}: SAC")
            })
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2))
            });
        if let Some(lut_series) = lut_yaw.get(i) {
            let points: Vec<(f64, f64)> = times(lut_series.len(), dt)
                .zip(lut_series.iter().copied())
                .collect();
            // The LUT's yaws of symmetric turbines coincide; dashes of different lengths let both
            // colours show where they overlap.
            let (dash, gap) = (6 + 5 * i as u32, 4 + 3 * i as u32);
            chart
                .draw_series(DashedLineSeries::new(
                    points,
                    dash,
                    gap,
                    colour.stroke_width(2),
                ))
                .map_err(err)?;
        }
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Mean and std per step over `episodes` (all of one length; the shortest sets it).
pub fn per_step_mean_std(episodes: &[&EpisodeSeries]) -> Vec<(f64, f64)> {
    let gains: Vec<Vec<f64>> = episodes.iter().map(|e| e.gain_pct()).collect();
    let steps = gains.iter().map(Vec::len).min().unwrap_or(0);
    (0..steps)
        .map(|k| {
            let column: Vec<f64> = gains.iter().map(|g| g[k]).collect();
            crate::report::stats::mean_std(&column).unwrap_or((f64::NAN, f64::NAN))
        })
        .collect()
}

/// Draws `case_mean_std.png` from SAC's episodes (seeds × boxes) and the LUT's (boxes).
pub fn draw_mean_std(
    path: &Path,
    choice: &CaseChoice,
    sac: &[&EpisodeSeries],
    lut: &[&EpisodeSeries],
) -> anyhow::Result<()> {
    common::fonts::register_with_plotters()?;
    let err = |e| plot_error(path, e);
    let root = BitMapBackend::new(path, (1300, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let sac_stats = per_step_mean_std(sac);
    let lut_stats = per_step_mean_std(lut);
    let dt = choice.dt_env_s;
    let t_end = sac_stats.len().max(1) as f64 * dt;
    let (lo, hi) = padded_range(
        sac_stats
            .iter()
            .chain(&lut_stats)
            .flat_map(|(m, s)| [m - s, m + s]),
        2.0,
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{} — {}: mean ± std over {} SAC episodes (seeds × boxes), {} LUT episodes (boxes)",
                choice.case,
                choice.sac,
                sac.len(),
                lut.len()
            ),
            (FONT, 17),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time since the first action (s)")
        .y_desc("farm power gain over Greedy (%)")
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    let beats = RGBColor(120, 200, 120).mix(0.25);
    let wins: Vec<Rectangle<(f64, f64)>> = sac_stats
        .iter()
        .zip(&lut_stats)
        .enumerate()
        .filter(|(_, (s, l))| s.0 > l.0)
        .map(|(k, _)| {
            Rectangle::new(
                [(k as f64 * dt, lo), ((k + 1) as f64 * dt, hi)],
                beats.filled(),
            )
        })
        .collect();
    chart
        .draw_series(wins)
        .map_err(err)?
        .label("SAC's mean above the LUT's")
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 24, y + 6)], beats.filled()));
    for (name, colour, stats) in [
        ("SAC", LEVEL_COLOURS[0], &sac_stats),
        ("LUT", LUT_COLOUR, &lut_stats),
    ] {
        if stats.is_empty() {
            continue;
        }
        let t: Vec<f64> = times(stats.len(), dt).collect();
        let mut band: Vec<(f64, f64)> = t
            .iter()
            .zip(stats.iter())
            .map(|(t, (m, s))| (*t, m + s))
            .collect();
        band.extend(
            t.iter()
                .zip(stats.iter())
                .rev()
                .map(|(t, (m, s))| (*t, m - s)),
        );
        chart
            .draw_series(std::iter::once(Polygon::new(
                band,
                colour.mix(0.18).filled(),
            )))
            .map_err(err)?;
        let line: Vec<(f64, f64)> = t
            .iter()
            .zip(stats.iter())
            .map(|(t, (m, _))| (*t, *m))
            .collect();
        let style = colour.stroke_width(2);
        let drawn = if name == "SAC" {
            chart.draw_series(LineSeries::new(line, style))
        } else {
            chart.draw_series(DashedLineSeries::new(line, 10, 5, style))
        };
        drawn
            .map_err(err)?
            .label(format!("{name} mean ± std"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    chart
        .draw_series(DashedLineSeries::new(
            vec![(0.0, 0.0), (t_end, 0.0)],
            3,
            4,
            GREEDY_COLOUR.stroke_width(2),
        ))
        .map_err(err)?
        .label("Greedy (0 %)")
        .legend(|(x, y)| {
            PathElement::new(vec![(x, y), (x + 24, y)], GREEDY_COLOUR.stroke_width(2))
        });
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The title part naming a run's snapshot, e.g. `SAC 50-s2 after 20k steps`.
pub fn sac_title(run: &str, step: u64) -> String {
    format!("SAC {run} after {} steps", step_label(step))
}
