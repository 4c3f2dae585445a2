//! `learning_curves.png`: the mean gain over seeds of every group (arm × level) at each snapshot, with a ± std
//! band, and the LUT and Greedy means as horizontal lines. Levels differ in colour and marker;
//! the references are dashed. When the snapshots crowd the start (a `snapshot_steps` list such as
//! 0, 1k, 2k, 5k, 10k, 20k, 50k), the step axis is a square-root axis so that the early ones stay
//! apart; its labels are still steps.

use std::path::Path;

use plotters::prelude::*;

use super::{
    draw_legend, ensure_font, level_colour, padded_range, plot_error, step_label, FONT,
    GREEDY_COLOUR, LUT_COLOUR,
};
use crate::report::data::Group;
use crate::report::summary::GroupCell;

/// Draws the curves of `cells` with the references `(name, mean gain)` to `path`.
pub fn draw(
    path: &Path,
    groups: &[Group],
    cells: &[GroupCell],
    references: &[(String, f64)],
) -> anyhow::Result<()> {
    ensure_font()?;
    let err = |e| plot_error(path, e);
    let root = BitMapBackend::new(path, (1100, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let steps: Vec<u64> = cells.iter().map(|c| c.step).collect();
    let axis = StepAxis::for_steps(&steps);
    let max_step = axis.x(steps.iter().copied().max().unwrap_or(1).max(1) as f64);
    let values = cells
        .iter()
        .flat_map(|c| [c.mean - c.std, c.mean + c.std])
        .chain(references.iter().map(|r| r.1));
    let (lo, hi) = padded_range(values, 2.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Mean gain over the Greedy farm on the evaluation grid (mean ± std over seeds)",
            (FONT, 20),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.02 * max_step..max_step * 1.02, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc("gain (%)")
        .x_label_formatter(&|x| step_label(axis.step(x.max(0.0)).round() as u64))
        .label_style((FONT, 15))
        .draw()
        .map_err(err)?;
    for (index, group) in groups.iter().enumerate() {
        let colour = level_colour(index);
        let mut own: Vec<&GroupCell> = cells.iter().filter(|c| c.group == *group).collect();
        own.sort_by_key(|c| c.step);
        if own.is_empty() {
            continue;
        }
        let mut band: Vec<(f64, f64)> = own
            .iter()
            .map(|c| (axis.x(c.step as f64), c.mean + c.std))
            .collect();
        band.extend(
            own.iter()
                .rev()
                .map(|c| (axis.x(c.step as f64), c.mean - c.std)),
        );
        chart
            .draw_series(std::iter::once(Polygon::new(
                band,
                colour.mix(0.15).filled(),
            )))
            .map_err(err)?;
        let line: Vec<(f64, f64)> = own
            .iter()
            .map(|c| (axis.x(c.step as f64), c.mean))
            .collect();
        let style = colour.stroke_width(3);
        chart
            .draw_series(LineSeries::new(line.clone(), style))
            .map_err(err)?
            .label(group.label())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3))
            });
        // The marker's shape follows the level, so that overlapping curves stay apart.
        let drawn = match index % 4 {
            0 => chart.draw_series(line.iter().map(|p| Circle::new(*p, 6, colour.filled()))),
            1 => chart.draw_series(
                line.iter()
                    .map(|p| TriangleMarker::new(*p, 8, colour.filled())),
            ),
            2 => chart.draw_series(
                line.iter()
                    .map(|p| Cross::new(*p, 7, colour.stroke_width(3))),
            ),
            _ => chart.draw_series(
                line.iter()
                    .map(|p| Circle::new(*p, 7, colour.stroke_width(3))),
            ),
        };
        drawn.map_err(err)?;
    }
    for (name, gain) in references {
        let colour = if name == "lut" {
            LUT_COLOUR
        } else {
            GREEDY_COLOUR
        };
        let (dash, gap) = if name == "lut" { (12, 6) } else { (4, 4) };
        let style = colour.stroke_width(2);
        let points = vec![(0.0, *gain), (max_step, *gain)];
        chart
            .draw_series(DashedLineSeries::new(points, dash, gap, style))
            .map_err(err)?
            .label(format!("{} {gain:+.2} %", name.to_uppercase()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// How steps map onto the x axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum StepAxis {
    /// `x = step`: snapshots evenly spread (an interval).
    Linear,
    /// `x = √step`: the snapshots crowd the start.
    Sqrt,
}

impl StepAxis {
    /// Square root when the smallest gap between distinct snapshot steps is under 1/20 of the
    /// largest step.
    fn for_steps(steps: &[u64]) -> Self {
        let mut distinct = steps.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        let max = distinct.last().copied().unwrap_or(0);
        let min_gap = distinct.windows(2).map(|w| w[1] - w[0]).min();
        match min_gap {
            Some(gap) if gap * 20 < max => StepAxis::Sqrt,
            _ => StepAxis::Linear,
        }
    }

    fn x(self, step: f64) -> f64 {
        match self {
            StepAxis::Linear => step,
            StepAxis::Sqrt => step.max(0.0).sqrt(),
        }
    }

    fn step(self, x: f64) -> f64 {
        match self {
            StepAxis::Linear => x,
            StepAxis::Sqrt => x * x,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn early_snapshots_get_a_square_root_axis() {
        assert_eq!(StepAxis::for_steps(&[0, 10_000, 20_000]), StepAxis::Linear);
        let early = [0, 1_000, 2_000, 5_000, 10_000, 20_000, 50_000];
        let axis = StepAxis::for_steps(&early);
        assert_eq!(axis, StepAxis::Sqrt);
        assert_eq!(axis.step(axis.x(5_000.0)), 5_000.0);
    }
}
