//! `heatmap.png`: the paper's summary figure: one row per pretraining level (per arm × level in a
//! study with arms), one column per
//! snapshot, each cell the mean gain over seeds (± their std) on the evaluation grid; the colour
//! bar is centred on 0 % (the Greedy farm) and marks the LUT's mean.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{plot_error, FONT};
use crate::report::data::Group;
use crate::report::labels::step_label;
use crate::report::summary::GroupCell;

const CELL_W: i32 = 130;
const CELL_H: i32 = 70;
/// Width of the label column for the shortest labels, px.
const MIN_LEFT: i32 = 150;
const TOP: i32 = 60;
const BAR_W: i32 = 24;

/// Blue for gains, red for losses, white at 0; `span` is the value of full colour.
pub fn diverging(value: f64, span: f64) -> RGBColor {
    let t = (value / span.max(1e-9)).clamp(-1.0, 1.0);
    let (end, t) = if t >= 0.0 {
        ((33.0, 102.0, 172.0), t)
    } else {
        ((178.0, 24.0, 43.0), -t)
    };
    let mix = |e: f64| (255.0 + (e - 255.0) * t).round() as u8;
    RGBColor(mix(end.0), mix(end.1), mix(end.2))
}

fn centred(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).pos(Pos::new(HPos::Center, VPos::Center))
}

/// Draws the heatmap of `cells` (groups × snapshots) with the LUT's mean `lut_mean` to `path`.
pub fn draw(
    path: &Path,
    groups: &[Group],
    steps: &[u64],
    cells: &[GroupCell],
    lut_mean: Option<f64>,
) -> anyhow::Result<()> {
    common::fonts::register_with_plotters()?;
    let err = |e| plot_error(path, e);
    // About 9 px per character of the 16 px labels, plus a margin.
    let longest = groups.iter().map(|g| g.label().chars().count()).max();
    let left = MIN_LEFT.max(9 * longest.unwrap_or(0) as i32 + 24);
    let width = ((left + CELL_W * steps.len() as i32 + 220) as u32).max(760);
    let height = (TOP + CELL_H * groups.len() as i32 + 70) as u32;
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let span = cells
        .iter()
        .map(|c| c.mean.abs())
        .chain(lut_mean.map(f64::abs))
        .fold(1.0f64, f64::max);
    root.draw_text(
        "Mean gain over the Greedy farm on the grid (%), mean ± std over seeds",
        &TextStyle::from((FONT, 18).into_font()),
        (10, 15),
    )
    .map_err(err)?;
    for (row, group) in groups.iter().enumerate() {
        let y = TOP + CELL_H * row as i32;
        root.draw_text(&group.label(), &centred(16), (left / 2, y + CELL_H / 2))
            .map_err(err)?;
        for (col, step) in steps.iter().enumerate() {
            let x = left + CELL_W * col as i32;
            let cell = cells.iter().find(|c| c.group == *group && c.step == *step);
            let colour = cell.map_or(RGBColor(235, 235, 235), |c| diverging(c.mean, span));
            root.draw(&Rectangle::new(
                [(x, y), (x + CELL_W, y + CELL_H)],
                colour.filled(),
            ))
            .map_err(err)?;
            root.draw(&Rectangle::new(
                [(x, y), (x + CELL_W, y + CELL_H)],
                WHITE.stroke_width(2),
            ))
            .map_err(err)?;
            if let Some(c) = cell {
                let ink = if (c.mean / span).abs() > 0.6 {
                    WHITE
                } else {
                    BLACK
                };
                let text = centred(20).color(&ink);
                root.draw_text(
                    &format!("{:+.2}", c.mean),
                    &text,
                    (x + CELL_W / 2, y + CELL_H / 2 - 10),
                )
                .map_err(err)?;
                let small = centred(14).color(&ink);
                let spread = match c.per_seed.len() {
                    1 => "1 seed".to_string(),
                    _ => format!("± {:.2}", c.std),
                };
                root.draw_text(&spread, &small, (x + CELL_W / 2, y + CELL_H / 2 + 14))
                    .map_err(err)?;
            } else {
                root.draw_text("n/a", &centred(16), (x + CELL_W / 2, y + CELL_H / 2))
                    .map_err(err)?;
            }
        }
    }
    let bottom = TOP + CELL_H * groups.len() as i32;
    for (col, step) in steps.iter().enumerate() {
        let x = left + CELL_W * col as i32 + CELL_W / 2;
        root.draw_text(&step_label(*step), &centred(16), (x, bottom + 16))
            .map_err(err)?;
    }
    root.draw_text(
        "environment steps of the snapshot",
        &centred(16),
        (left + CELL_W * steps.len() as i32 / 2, bottom + 44),
    )
    .map_err(err)?;
    colour_bar(
        &root,
        left + CELL_W * steps.len() as i32 + 30,
        bottom,
        span,
        lut_mean,
    )
    .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn colour_bar(
    root: &Area<'_>,
    x: i32,
    bottom: i32,
    span: f64,
    lut_mean: Option<f64>,
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>> {
    let (top, steps) = (TOP, 100);
    let height = bottom - top;
    let y_of = |v: f64| bottom - ((v + span) / (2.0 * span) * f64::from(height)).round() as i32;
    for k in 0..steps {
        let v0 = -span + 2.0 * span * f64::from(k) / f64::from(steps);
        let v1 = -span + 2.0 * span * f64::from(k + 1) / f64::from(steps);
        root.draw(&Rectangle::new(
            [(x, y_of(v1)), (x + BAR_W, y_of(v0))],
            diverging(0.5 * (v0 + v1), span).filled(),
        ))?;
    }
    root.draw(&Rectangle::new([(x, top), (x + BAR_W, bottom)], BLACK))?;
    let label = TextStyle::from((FONT, 14).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for v in [-span, -span / 2.0, 0.0, span / 2.0, span] {
        root.draw(&PathElement::new(
            vec![(x + BAR_W, y_of(v)), (x + BAR_W + 5, y_of(v))],
            BLACK,
        ))?;
        root.draw_text(&format!("{v:+.1}"), &label, (x + BAR_W + 8, y_of(v)))?;
    }
    if let Some(lut) = lut_mean {
        let y = y_of(lut.clamp(-span, span));
        root.draw(&PathElement::new(
            vec![(x - 6, y), (x + BAR_W + 6, y)],
            BLACK.stroke_width(4),
        ))?;
        root.draw_text(
            &format!("LUT {lut:+.2}"),
            &TextStyle::from((FONT, 15).into_font()).pos(Pos::new(HPos::Left, VPos::Center)),
            (x + BAR_W + 55, y),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_colour_scale_is_white_at_zero_and_saturates() {
        assert_eq!(diverging(0.0, 5.0), RGBColor(255, 255, 255));
        assert_eq!(diverging(9.0, 5.0), RGBColor(33, 102, 172));
        assert_eq!(diverging(-5.0, 5.0), RGBColor(178, 24, 43));
    }
}
