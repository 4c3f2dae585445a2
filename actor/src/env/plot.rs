//! The single-case figure of an episode, like the paper's: the % farm power gain versus the baseline
//! farm over time on top (per step and its running mean), the yaw of every turbine below.
//!
//! Text is drawn with the font shipped in [`common::fonts`], so it renders on any machine.

use std::path::Path;

use common::fonts::{register_with_plotters, SANS_SERIF};
use plotters::prelude::*;

use super::error::EnvError;

/// The time series the figure shows.
#[derive(Debug, Clone, Default)]
pub struct EpisodeSeries {
    /// End time of every step since the episode's first action, s.
    pub time_s: Vec<f64>,
    /// Farm power gain versus the baseline farm per step, %.
    pub gain_pct: Vec<f64>,
    /// Agent yaw per step, one vector per turbine, degrees.
    pub yaw_deg: Vec<Vec<f64>>,
}

/// `[lo, hi]` of `values` widened by 5 % (and to at least `min_span`).
fn padded_range<'a>(values: impl Iterator<Item = &'a f64>, min_span: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-min_span / 2.0, min_span / 2.0);
    }
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo) * 1.05).max(min_span / 2.0);
    (mid - half, mid + half)
}

/// Draws `series` into a PNG at `path` with the caption `title`.
pub fn plot_episode(path: &Path, title: &str, series: &EpisodeSeries) -> Result<(), EnvError> {
    let err = |reason: String| EnvError::Plot {
        path: path.to_path_buf(),
        reason,
    };
    register_with_plotters().map_err(|e| err(e.to_string()))?;
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let root = root
        .titled(title, (SANS_SERIF, 24))
        .map_err(|e| err(e.to_string()))?;
    let (top, bottom) = root.split_vertically(400);
    let t_end = series.time_s.last().copied().unwrap_or(1.0).max(1.0);
    let t0 = series
        .time_s
        .first()
        .copied()
        .unwrap_or(0.0)
        .min(t_end - 1.0);
    let mut running = Vec::with_capacity(series.gain_pct.len());
    let mut sum = 0.0;
    for (k, g) in series.gain_pct.iter().enumerate() {
        sum += g;
        running.push(sum / (k + 1) as f64);
    }

    let (g_lo, g_hi) = padded_range(series.gain_pct.iter(), 2.0);
    let mut gain = ChartBuilder::on(&top)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t_end, g_lo..g_hi)
        .map_err(|e| err(e.to_string()))?;
    gain.configure_mesh()
        .y_desc("farm power gain vs baseline [%]")
        .draw()
        .map_err(|e| err(e.to_string()))?;
    let points = |ys: &[f64]| -> Vec<(f64, f64)> {
        series
            .time_s
            .iter()
            .copied()
            .zip(ys.iter().copied())
            .collect()
    };
    gain.draw_series(LineSeries::new(points(&series.gain_pct), BLUE.mix(0.5)))
        .map_err(|e| err(e.to_string()))?
        .label("per step")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE.mix(0.5)));
    gain.draw_series(LineSeries::new(points(&running), BLACK.stroke_width(2)))
        .map_err(|e| err(e.to_string()))?
        .label("running mean")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    gain.draw_series(LineSeries::new(
        [(t0, 0.0), (t_end, 0.0)],
        RGBColor(150, 150, 150),
    ))
    .map_err(|e| err(e.to_string()))?;
    gain.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(e.to_string()))?;

    let (y_lo, y_hi) = padded_range(series.yaw_deg.iter().flatten(), 10.0);
    let mut yaw = ChartBuilder::on(&bottom)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t_end, y_lo..y_hi)
        .map_err(|e| err(e.to_string()))?;
    yaw.configure_mesh()
        .x_desc("time [s]")
        .y_desc("yaw [deg]")
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for (i, turbine) in series.yaw_deg.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        yaw.draw_series(LineSeries::new(points(turbine), colour.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label(format!("turbine {i}"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    yaw.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present()
        .map_err(|e| err(format!("cannot write: {e}")))
}
