//! The report's PNG figures (plotters, bitmap backend), drawn from stored results only.
//!
//! * [`heatmap`]: mean gain per level × snapshot, the LUT's mean marked on the colour bar.
//! * [`boxplots`]: per-case gains by wind speed and by direction at chosen snapshots.
//! * [`curves`]: mean ± std over seeds per level against the snapshots, LUT and Greedy lines.
//! * [`case`]: one case over time: SAC vs LUT vs Greedy, and mean ± std over seeds × boxes.
//! * [`flow`]: the wake field of an evaluation episode, replayed by the `actor` binary.
//!
//! Overlapping lines stay apart by colour, marker and dash pattern together. Text is drawn with
//! the font shipped in [`common::fonts`] (registered by [`ensure_font`], which every figure of the
//! learner calls), so it renders on any machine.

pub mod boxplots;
pub mod case;
pub mod curves;
pub mod flow;
pub mod heatmap;

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, bail};
use common::fonts::{DEJAVU_SANS_TTF, SANS_SERIF};
use plotters::prelude::*;
use plotters::style::FontStyle;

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

/// Registers the shipped font with plotters, once per process.
pub fn ensure_font() -> anyhow::Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let registered = REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU_SANS_TTF).is_ok()
    });
    anyhow::ensure!(
        *registered,
        "the shipped font common/fonts/DejaVuSans.ttf does not load"
    );
    Ok(())
}

/// A plotters error as an error naming the figure.
pub fn plot_error(path: &Path, error: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("figure {}: {error}", path.display())
}

/// The name a level has in the paper (0/10/50/200 demonstrations = None/Small/Medium/Large).
pub fn level_label(demo_episodes: u64) -> String {
    let paper = match demo_episodes {
        0 => "None",
        10 => "Small",
        50 => "Medium",
        200 => "Large",
        _ => return format!("{demo_episodes} demos"),
    };
    format!("{paper} ({demo_episodes})")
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

/// Mean and (sample) standard deviation of the finite `values`; `None` when there are none.
pub fn mean_std(values: &[f64]) -> Option<(f64, f64)> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return None;
    }
    let n = finite.len() as f64;
    let mean = finite.iter().sum::<f64>() / n;
    let var = if finite.len() > 1 {
        finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    Some((mean, var.sqrt()))
}

/// A step count for axes and titles: `250k`, `1.5M`, `900`.
pub fn step_label(step: u64) -> String {
    match step {
        s if s >= 1_000_000 && s % 100_000 == 0 => format!("{}M", s as f64 / 1e6),
        s if s >= 1_000 && s % 100 == 0 => format!("{}k", s as f64 / 1e3),
        s => s.to_string(),
    }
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
    fn labels_and_statistics() {
        assert_eq!(level_label(50), "Medium (50)");
        assert_eq!(level_label(3), "3 demos");
        assert_eq!(step_label(250_000), "250k");
        assert_eq!(step_label(1_000_000), "1M");
        assert_eq!(step_label(75), "75");
        let (m, s) = mean_std(&[1.0, 3.0, f64::NAN]).unwrap();
        assert_eq!((m, s), (2.0, 2f64.sqrt()));
        assert!(mean_std(&[]).is_none());
        let (lo, hi) = padded_range([1.0, 2.0], 4.0);
        assert_eq!((lo, hi), (-0.5, 3.5));
    }
}
