//! `boxplots.png`: the distribution of per-case gains by wind speed (left) and by wind direction
//! (right) at chosen snapshots (one row each), the groups (levels, or arm × level) side by side in
//! each category and the LUT as the last box (as the paper's box-plot figure, with the LUT added
//! for reference).
//!
//! A box spans the quartiles with the median as a line; whiskers reach the furthest case within
//! 1.5 × the inter-quartile range; cases beyond are drawn as rings.

use std::path::Path;

use plotters::prelude::*;

use super::{level_colour, padded_range, plot_error, FONT, LUT_COLOUR};
use crate::report::data::{EvalRow, StudyData};
use crate::report::labels::step_label;

/// Quartiles and whiskers of a sample.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxStats {
    /// Lower whisker.
    pub low: f64,
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// Upper whisker.
    pub high: f64,
    /// Values beyond the whiskers.
    pub outliers: Vec<f64>,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos.fract());
    let next = sorted[(i + 1).min(sorted.len() - 1)];
    sorted[i] + frac * (next - sorted[i])
}

/// The box of `values` (`None` when empty).
pub fn box_stats(values: &[f64]) -> Option<BoxStats> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let (q1, median, q3) = (quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75));
    let reach = 1.5 * (q3 - q1);
    let low = v
        .iter()
        .copied()
        .find(|x| *x >= q1 - reach)
        .unwrap_or(q1)
        .min(q1);
    let high = v
        .iter()
        .rev()
        .copied()
        .find(|x| *x <= q3 + reach)
        .unwrap_or(q3)
        .max(q3);
    let outliers = v
        .iter()
        .copied()
        .filter(|x| *x < low || *x > high)
        .collect();
    Some(BoxStats {
        low,
        q1,
        median,
        q3,
        high,
        outliers,
    })
}

/// One group of boxes: a label and `(colour, stats)` per box.
type Category = (String, Vec<(RGBColor, Option<BoxStats>)>);

fn categories(
    data: &StudyData,
    step: u64,
    key: fn(&EvalRow) -> f64,
    lut_rows: &[&EvalRow],
) -> Vec<Category> {
    let mut values: Vec<f64> = data
        .runs
        .iter()
        .flat_map(|r| r.rows.iter())
        .map(key)
        .collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    let groups = data.groups();
    values
        .into_iter()
        .map(|value| {
            let mut boxes: Vec<(RGBColor, Option<BoxStats>)> = groups
                .iter()
                .enumerate()
                .map(|(i, group)| {
                    let gains: Vec<f64> = data
                        .runs_of(group)
                        .flat_map(|run| run.policy_rows(step))
                        .filter(|r| key(r) == value)
                        .map(|r| r.gain_pct)
                        .collect();
                    (level_colour(i), box_stats(&gains))
                })
                .collect();
            let lut: Vec<f64> = lut_rows
                .iter()
                .filter(|r| key(r) == value)
                .map(|r| r.gain_pct)
                .collect();
            boxes.push((LUT_COLOUR, box_stats(&lut)));
            (format!("{value}"), boxes)
        })
        .collect()
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn panel(
    area: &Area<'_>,
    path: &Path,
    title: &str,
    x_desc: &str,
    groups: &[Category],
) -> anyhow::Result<()> {
    let err = |e| plot_error(path, e);
    let values = groups.iter().flat_map(|g| g.1.iter()).flat_map(|(_, s)| {
        s.iter()
            .flat_map(|s| s.outliers.iter().copied().chain([s.low, s.high]))
    });
    let (lo, hi) = padded_range(values, 2.0);
    let n = groups.len().max(1);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                groups
                    .get(i as usize)
                    .map_or(String::new(), |g| g.0.clone())
            } else {
                String::new()
            }
        })
        .disable_x_mesh()
        .x_desc(x_desc)
        .y_desc("gain (%)")
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(-0.5, 0.0), (n as f64 - 0.5, 0.0)],
            BLACK.mix(0.4),
        )))
        .map_err(err)?;
    for (c, (_, boxes)) in groups.iter().enumerate() {
        let m = boxes.len() as f64;
        for (k, (colour, stats)) in boxes.iter().enumerate() {
            let Some(s) = stats else { continue };
            let centre = c as f64 - 0.4 + 0.8 * (k as f64 + 0.5) / m;
            let half = 0.3 / m;
            let line = colour.stroke_width(2);
            chart
                .draw_series([
                    Rectangle::new(
                        [(centre - half, s.q1), (centre + half, s.q3)],
                        colour.mix(0.35).filled(),
                    ),
                    Rectangle::new([(centre - half, s.q1), (centre + half, s.q3)], line),
                ])
                .map_err(err)?;
            chart
                .draw_series([
                    PathElement::new(
                        vec![(centre - half, s.median), (centre + half, s.median)],
                        BLACK.stroke_width(2),
                    ),
                    PathElement::new(vec![(centre, s.q3), (centre, s.high)], line),
                    PathElement::new(vec![(centre, s.q1), (centre, s.low)], line),
                    PathElement::new(
                        vec![(centre - half / 2.0, s.high), (centre + half / 2.0, s.high)],
                        line,
                    ),
                    PathElement::new(
                        vec![(centre - half / 2.0, s.low), (centre + half / 2.0, s.low)],
                        line,
                    ),
                ])
                .map_err(err)?;
            chart
                .draw_series(
                    s.outliers
                        .iter()
                        .map(|y| Circle::new((centre, *y), 4, line)),
                )
                .map_err(err)?;
        }
    }
    Ok(())
}

/// Draws the box plots at `steps` to `path`.
pub fn draw(path: &Path, data: &StudyData, steps: &[u64]) -> anyhow::Result<()> {
    common::fonts::register_with_plotters()?;
    let err = |e| plot_error(path, e);
    let rows = steps.len().max(1);
    let labels: Vec<(String, RGBColor)> = data
        .groups()
        .iter()
        .enumerate()
        .map(|(i, g)| (g.label(), level_colour(i)))
        .chain(std::iter::once(("LUT".to_string(), LUT_COLOUR)))
        .collect();
    // The legend's entries left to right, wrapping onto more lines when they fill the width.
    const WIDTH: i32 = 1400;
    let mut places = Vec::new();
    let (mut x, mut y) = (20, 20);
    for (label, _) in &labels {
        let advance = 40 + 10 * label.chars().count() as i32;
        if x > 20 && x + advance > WIDTH {
            (x, y) = (20, y + 28);
        }
        places.push((x, y));
        x += advance;
    }
    let legend_h = (y + 40) as u32;
    let root =
        BitMapBackend::new(path, (WIDTH as u32, legend_h + 380 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (legend, body) = root.split_vertically(legend_h);
    let references = data.references();
    let lut_rows: Vec<&EvalRow> = references
        .iter()
        .find(|(n, _, _)| n == "lut")
        .map(|(_, _, rows)| rows.clone())
        .unwrap_or_default();
    for ((label, colour), (x, y)) in labels.iter().zip(places) {
        legend
            .draw(&Rectangle::new(
                [(x, y), (x + 24, y + 20)],
                colour.mix(0.6).filled(),
            ))
            .map_err(err)?;
        legend
            .draw_text(
                label,
                &TextStyle::from((FONT, 16).into_font()),
                (x + 30, y + 2),
            )
            .map_err(err)?;
    }
    let panels = body.split_evenly((rows, 2));
    for (row, step) in steps.iter().enumerate() {
        let by_ws = categories(data, *step, |r| r.ws_ms, &lut_rows);
        let by_wd = categories(data, *step, |r| r.wd_deg, &lut_rows);
        let when = format!("after {} steps", step_label(*step));
        panel(
            &panels[2 * row],
            path,
            &format!("by wind speed, {when}"),
            "wind speed (m/s)",
            &by_ws,
        )?;
        panel(
            &panels[2 * row + 1],
            path,
            &format!("by wind direction, {when}"),
            "wind direction (deg)",
            &by_wd,
        )?;
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_statistics_follow_the_quartiles_and_clip_outliers() {
        let s = box_stats(&[1.0, 2.0, 3.0, 4.0, 5.0, 100.0]).unwrap();
        assert_eq!((s.q1, s.median), (2.25, 3.5));
        assert_eq!(s.high, 5.0, "100 is an outlier");
        assert_eq!((s.low, s.outliers.clone()), (1.0, vec![100.0]));
        // With few cases an outlier can pull the quartile past the next case: whiskers never
        // end inside the box.
        let few = box_stats(&[-20.0, -3.6, -0.3, 1.2]).unwrap();
        assert!(few.low <= few.q1 && few.high >= few.q3, "{few:?}");
        assert!(box_stats(&[f64::NAN]).is_none());
    }
}
