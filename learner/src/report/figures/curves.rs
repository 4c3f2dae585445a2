//! `learning_curves.png`: the mean gain over seeds of every group (arm × level) at each snapshot, with a ± std
//! band, and the LUT and Greedy means as horizontal lines. Groups differ in colour and marker
//! together (six colours × four markers, so up to 24 groups stay apart); the references are
//! dashed. The legend sits in a column of its own right of the plot, so that it hides no curve.
//! When the snapshots crowd the start (a `snapshot_steps` list such as 0, 1k, 2k, 5k, 10k, 20k,
//! 50k), the step axis is a square-root axis so that the early ones stay apart, with a grid line
//! and a label at every snapshot step.

use std::path::Path;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{level_colour, padded_range, plot_error, FONT, GREEDY_COLOUR, LUT_COLOUR};
use crate::report::data::Group;
use crate::report::labels::step_label;
use crate::report::summary::GroupCell;

/// Width of the figure and of its plot (the rest is the legend column), in pixels.
const SIZE_PX: (u32, u32) = (1400, 650);
const PLOT_WIDTH_PX: u32 = 1040;

/// What a curve figure shows: its caption and the label of its value axis.
pub struct CurveTexts<'a> {
    /// The caption above the plot.
    pub caption: &'a str,
    /// The label of the y axis.
    pub y_desc: &'a str,
}

/// The learning curves' texts: the mean evaluation gain per snapshot.
pub const GAIN: CurveTexts<'static> = CurveTexts {
    caption: "Mean gain over the Greedy farm on the evaluation grid (mean ± std over seeds)",
    y_desc: "gain (%)",
};

/// The training energy's texts: the mean training reward over the online steps so far.
pub const TRAINING_ENERGY: CurveTexts<'static> = CurveTexts {
    caption: "Training energy: mean power gain over the baseline farm of every online step so far",
    y_desc: "mean training gain so far (%)",
};

/// Draws the curves of `groups`' `cells` with the references `(name, mean value)` to `path`. Each
/// group comes with its style index (its place among all the study's groups), so that a group has
/// the same colour and marker in every figure that shows it.
pub fn draw(
    path: &Path,
    texts: &CurveTexts<'_>,
    groups: &[(usize, Group)],
    cells: &[GroupCell],
    references: &[(String, f64)],
) -> anyhow::Result<()> {
    common::fonts::register_with_plotters()?;
    let err = |e| plot_error(path, e);
    let root = BitMapBackend::new(path, SIZE_PX).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (plot, legend) = root.split_horizontally(PLOT_WIDTH_PX);
    let mut steps: Vec<u64> = cells.iter().map(|c| c.step).collect();
    steps.sort_unstable();
    steps.dedup();
    let axis = StepAxis::for_steps(&steps);
    let max_step = axis.x(steps.last().copied().unwrap_or(1).max(1) as f64);
    let values = cells
        .iter()
        .filter(|c| groups.iter().any(|(_, g)| *g == c.group))
        .flat_map(|c| [c.mean - c.std, c.mean + c.std])
        .chain(references.iter().map(|r| r.1));
    let (lo, hi) = padded_range(values, 2.0);
    let mut chart = ChartBuilder::on(&plot)
        .caption(texts.caption, (FONT, 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.02 * max_step..max_step * 1.02, lo..hi)
        .map_err(err)?;
    let own_ticks = axis == StepAxis::Sqrt;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc(texts.y_desc)
        .x_labels(if own_ticks { 0 } else { 10 })
        .x_label_formatter(&|x| step_label(axis.step(x.max(0.0)).round() as u64))
        .label_style((FONT, 15))
        .draw()
        .map_err(err)?;
    if own_ticks {
        let grid = BLACK.mix(0.15).stroke_width(1);
        let label = TextStyle::from((FONT, 15).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        for &step in &steps {
            let x = axis.x(step as f64);
            chart
                .draw_series(LineSeries::new([(x, lo), (x, hi)], grid))
                .map_err(err)?;
            let (px, py) = chart.backend_coord(&(x, lo));
            plot.draw(&Text::new(step_label(step), (px, py + 6), label.clone()))
                .map_err(err)?;
        }
    }
    for (index, group) in groups.iter().map(|(i, g)| (*i, g)) {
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
        chart
            .draw_series(LineSeries::new(line.clone(), colour.stroke_width(3)))
            .map_err(err)?;
        for point in &line {
            draw_marker(&plot, chart.backend_coord(point), index, colour).map_err(err)?;
        }
    }
    for (name, gain) in references {
        let points = vec![(0.0, *gain), (max_step, *gain)];
        let (dash, gap) = reference_dash(name);
        chart
            .draw_series(DashedLineSeries::new(
                points,
                dash,
                gap,
                reference_colour(name).stroke_width(2),
            ))
            .map_err(err)?;
    }
    draw_legend_column(&legend, groups, references).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Colour of a reference controller's line.
fn reference_colour(name: &str) -> RGBColor {
    if name == "lut" {
        LUT_COLOUR
    } else {
        GREEDY_COLOUR
    }
}

/// Dash and gap lengths (pixels) of a reference controller's line.
fn reference_dash(name: &str) -> (u32, u32) {
    if name == "lut" {
        (12, 6)
    } else {
        (4, 4)
    }
}

/// Draws the marker of group number `index` at pixel `at`: its shape cycles through four, so
/// that groups sharing a colour (every sixth) still differ.
fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    index: usize,
    colour: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match index % 4 {
        0 => area.draw(&Circle::new(at, 6, colour.filled())),
        1 => area.draw(&TriangleMarker::new(at, 8, colour.filled())),
        2 => area.draw(&Cross::new(at, 7, colour.stroke_width(3))),
        _ => area.draw(&Circle::new(at, 7, colour.stroke_width(3))),
    }
}

/// The legend column: every group's line and marker with its label, then the references.
fn draw_legend_column<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    groups: &[(usize, Group)],
    references: &[(String, f64)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    const TOP_PX: i32 = 60;
    const ROW_PX: i32 = 26;
    let text = TextStyle::from((FONT, 15).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let row = |i: usize| TOP_PX + ROW_PX * i as i32;
    for (place, (index, group)) in groups.iter().enumerate() {
        let (y, colour, index) = (row(place), level_colour(*index), *index);
        area.draw(&PathElement::new(
            vec![(8, y), (48, y)],
            colour.stroke_width(3),
        ))?;
        draw_marker(area, (28, y), index, colour)?;
        area.draw(&Text::new(group.label(), (58, y), text.clone()))?;
    }
    for (offset, (name, gain)) in references.iter().enumerate() {
        let y = row(groups.len() + offset);
        let (dash, gap) = reference_dash(name);
        area.draw(&DashedPathElement::new(
            vec![(8, y), (48, y)],
            dash,
            gap,
            reference_colour(name).stroke_width(2),
        ))?;
        let label = format!("{} {gain:+.2} %", name.to_uppercase());
        area.draw(&Text::new(label, (58, y), text.clone()))?;
    }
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
