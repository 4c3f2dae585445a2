//! The single-case figure of an episode, like the paper's: the % farm power gain versus the baseline
//! farm over time on top (per step and its running mean), the yaw of every turbine below.
//!
//! Text needs a TrueType font: the first of [`FONT_PATHS`] that exists (or the file named by the
//! `ACTOR_PLOT_FONT` environment variable) is used; without one the figure is drawn without text.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use super::error::EnvError;

/// Where a sans-serif TrueType font is looked for.
pub const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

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

/// Registers a font once; whether text can be drawn.
fn font_available() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        let from_env = std::env::var("ACTOR_PLOT_FONT").ok();
        let candidates = from_env.iter().map(String::as_str).chain(FONT_PATHS);
        for path in candidates {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        tracing::warn!("no TrueType font found (set ACTOR_PLOT_FONT); the plot has no text");
        false
    })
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
    let text = font_available();
    let err = |reason: String| EnvError::Plot {
        path: path.to_path_buf(),
        reason,
    };
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let root = if text {
        root.titled(title, ("sans-serif", 24))
            .map_err(|e| err(e.to_string()))?
    } else {
        root
    };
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
    let mut chart = ChartBuilder::on(&top);
    chart.margin(12);
    if text {
        chart.x_label_area_size(36).y_label_area_size(60);
    }
    let mut gain = chart
        .build_cartesian_2d(t0..t_end, g_lo..g_hi)
        .map_err(|e| err(e.to_string()))?;
    if text {
        gain.configure_mesh()
            .y_desc("farm power gain vs baseline [%]")
            .draw()
            .map_err(|e| err(e.to_string()))?;
    }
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
    if text {
        gain.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(e.to_string()))?;
    }

    let (y_lo, y_hi) = padded_range(series.yaw_deg.iter().flatten(), 10.0);
    let mut chart = ChartBuilder::on(&bottom);
    chart.margin(12);
    if text {
        chart.x_label_area_size(40).y_label_area_size(60);
    }
    let mut yaw = chart
        .build_cartesian_2d(t0..t_end, y_lo..y_hi)
        .map_err(|e| err(e.to_string()))?;
    if text {
        yaw.configure_mesh()
            .x_desc("time [s]")
            .y_desc("yaw [deg]")
            .draw()
            .map_err(|e| err(e.to_string()))?;
    }
    for (i, turbine) in series.yaw_deg.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        yaw.draw_series(LineSeries::new(points(turbine), colour.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label(format!("turbine {i}"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    if text {
        yaw.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(e.to_string()))?;
    }
    root.present()
        .map_err(|e| err(format!("cannot write: {e}")))
}
