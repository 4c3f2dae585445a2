//! The report's PNG figures (plotters, bitmap backend), drawn from stored results only.
//!
//! * [`heatmap`]: mean gain per level × snapshot, the LUT's mean marked on the colour bar.
//! * [`boxplots`]: per-case gains by wind speed and by direction at chosen snapshots.
//! * [`case_grid`]: per wind speed × direction gains of each group and reference, whole grid.
//! * [`curves`]: mean ± std over seeds per level against the snapshots, LUT and Greedy lines.
//! * [`case`]: one case over time: SAC vs LUT vs Greedy, and mean ± std over seeds × boxes.
//! * [`flow`]: the wake field of an evaluation episode, replayed by the `actor` binary.
//!
//! Overlapping lines stay apart by colour, marker and dash pattern together. Text is drawn with
//! the font shipped in [`common::fonts`] (registered by `common::fonts::register_with_plotters`, which every
//! figure of the learner calls first), so it renders on any machine.

pub mod boxplots;
pub mod case;
pub mod case_grid;
pub mod curves;
pub mod flow;
pub mod heatmap;

use std::path::Path;

use anyhow::{anyhow, bail};
use common::fonts::SANS_SERIF;
use plotters::prelude::*;

/// The font family every figure uses.
pub const FONT: &str = SANS_SERIF;

/// Colours of the pretraining levels, in level order (colour-blind safe, Okabe–Ito).
pub const LEVEL_COLOURS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
];
/// Colour of the LUT controller.
pub const LUT_COLOUR: RGBColor = RGBColor(200, 30, 30);
/// Colour of the Greedy (zero-yaw) controller.
pub const GREEDY_COLOUR: RGBColor = RGBColor(60, 60, 60);

/// A plotters error as an error naming the figure.
pub fn plot_error(path: &Path, error: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("figure {}: {error}", path.display())
}

/// The level's colour.
pub fn level_colour(index: usize) -> RGBColor {
    LEVEL_COLOURS[index % LEVEL_COLOURS.len()]
}

/// `[lo, hi]` of the finite `values`, widened by 8 % and to at least `min_span`.
pub fn padded_range(values: impl IntoIterator<Item = f64>, min_span: f64) -> (f64, f64) {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-min_span / 2.0, min_span / 2.0);
    }
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo) * 1.08).max(min_span / 2.0);
    (mid - half, mid + half)
}

/// Draws the legend of `chart` at `position` (every figure's legend style).
pub fn draw_legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
}

/// Fails unless the PNG at `path` was written (a figure with no data is an error, not a blank).
pub fn check_written(path: &Path) -> anyhow::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if m.len() > 0 => Ok(()),
        _ => bail!("figure {} was not written", path.display()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_padded_and_never_empty() {
        let (lo, hi) = padded_range([1.0, 2.0], 4.0);
        assert_eq!((lo, hi), (-0.5, 3.5));
        assert_eq!(padded_range([f64::NAN], 2.0), (-1.0, 1.0));
    }
}
