//! The learning-curve figure of a run, redrawn after every evaluation round; text uses the font
//! shipped in [`common::fonts`] (registered by `common::fonts::register_with_plotters`).
//!
//! * the learning curve: mean evaluation gain (%) of the policy over the evaluation grid at each
//!   snapshot (the paper's heat-map row for one pretraining level), with every reference
//!   controller's mean gain as a dashed horizontal line (the paper's LUT tick).

use common::controller::MEAN_ACTION_POLICY;
use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{anyhow, Context};
use common::csv_rows;
use common::fonts::SANS_SERIF;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::records::eval_csv::EvalRow;

/// Mean gain per (controller, snapshot step) from an `eval.csv`.
pub fn mean_gains(eval_csv: &Path) -> anyhow::Result<BTreeMap<String, BTreeMap<u64, f64>>> {
    let rows = csv_rows::read_named::<EvalRow>(eval_csv)?.rows;
    let mut sums: BTreeMap<String, BTreeMap<u64, (f64, usize)>> = BTreeMap::new();
    for row in rows.into_iter().map(|r| r.value) {
        let entry = sums
            .entry(row.controller)
            .or_default()
            .entry(row.snapshot_step)
            .or_insert((0.0, 0));
        entry.0 += row.gain_pct;
        entry.1 += 1;
    }
    Ok(sums
        .into_iter()
        .map(|(c, steps)| {
            (
                c,
                steps
                    .into_iter()
                    .map(|(s, (sum, n))| (s, sum / n as f64))
                    .collect(),
            )
        })
        .collect())
}

/// Figure size, pixels.
const SIZE_PX: (u32, u32) = (1000, 600);
/// Width of the legend column at the right, pixels.
const LEGEND_WIDTH_PX: u32 = 220;
/// Colour of the policy's curve.
const POLICY_COLOUR: RGBColor = RGBColor(31, 119, 180);
/// Colours of the reference controllers' lines.
const REFERENCE_COLOURS: [RGBColor; 4] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(0, 0, 0),
];

/// Draws the learning curve of `eval_csv` into the PNG `out`.
pub fn learning_curve(eval_csv: &Path, out: &Path) -> anyhow::Result<()> {
    let gains = mean_gains(eval_csv)?;
    let policy = gains.get("policy").cloned().unwrap_or_default();
    let references: Vec<(&String, f64)> = gains
        .iter()
        .filter(|(c, _)| c.as_str() != "policy" && c.as_str() != MEAN_ACTION_POLICY)
        .filter_map(|(c, steps)| steps.values().next().map(|g| (c, *g)))
        .collect();
    let values = policy
        .values()
        .copied()
        .chain(references.iter().map(|r| r.1));
    let (lo, hi) = values.fold((0.0f64, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = ((hi - lo) * 0.1).max(0.5);
    let max_step = policy.keys().copied().max().unwrap_or(0).max(1) as f64;

    common::fonts::register_with_plotters()?;
    let fail = |e: String| anyhow!("plot {}: {e}", out.display());
    let root = BitMapBackend::new(out, SIZE_PX).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let (plot_area, legend_area) = root.split_horizontally(SIZE_PX.0 - LEGEND_WIDTH_PX);
    let x_end = max_step * 1.02;
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(
            "Mean farm power gain vs the baseline farm",
            (SANS_SERIF, 24),
        )
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_end, (lo - pad)..(hi + pad))
        .map_err(|e| fail(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc("gain (%)")
        .x_label_formatter(&|step| format!("{step:.0}"))
        .y_label_formatter(&|gain| format!("{gain:.1}"))
        .light_line_style(WHITE)
        .label_style((SANS_SERIF, 15))
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    let zero = RGBColor(136, 136, 136);
    chart
        .draw_series(LineSeries::new([(0.0, 0.0), (x_end, 0.0)], zero))
        .map_err(|e| fail(e.to_string()))?;

    let policy_style = POLICY_COLOUR.stroke_width(2);
    let curve: Vec<(f64, f64)> = policy.iter().map(|(s, g)| (*s as f64, *g)).collect();
    chart
        .draw_series(LineSeries::new(curve.iter().copied(), policy_style))
        .map_err(|e| fail(e.to_string()))?;
    chart
        .draw_series(
            curve
                .iter()
                .map(|&p| Circle::new(p, 4, POLICY_COLOUR.filled())),
        )
        .map_err(|e| fail(e.to_string()))?;
    let mut legend = vec![("SAC policy".to_string(), policy_style, false)];
    for ((name, gain), colour) in references.iter().zip(REFERENCE_COLOURS.iter().cycle()) {
        let style = colour.stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, *gain), (x_end, *gain)],
                10,
                6,
                style,
            ))
            .map_err(|e| fail(e.to_string()))?;
        legend.push((format!("{name} ({gain:+.2} %)"), style, true));
    }

    // The legend stands in its own column, clear of the curves.
    for (k, (label, style, dashed)) in legend.into_iter().enumerate() {
        let y = 70 + 28 * k as i32;
        let line = [(8, y), (40, y)];
        let drawn = if dashed {
            legend_area.draw(&DashedPathElement::new(line, 8, 5, style))
        } else {
            legend_area.draw(&PathElement::new(line, style))
        };
        drawn
            .and_then(|()| legend_area.draw(&Text::new(label, (48, y - 9), (SANS_SERIF, 16))))
            .map_err(|e| fail(e.to_string()))?;
    }
    root.present()
        .with_context(|| format!("writing {}", out.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learning_curve_reads_eval_rows_and_draws_a_png() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("eval.csv");
        let row = |snapshot_step, controller: &str, gain_pct| EvalRow {
            snapshot_step,
            controller: controller.into(),
            gain_pct,
            ..EvalRow::default()
        };
        let mut log = crate::records::dir::CsvLog::append(&csv).unwrap();
        for r in [
            row(0, "policy", -2.0),
            row(0, "policy", -4.0),
            row(0, "lut", 5.5),
            row(1000, "policy", 1.5),
        ] {
            log.row(&r).unwrap();
        }
        let gains = mean_gains(&csv).unwrap();
        assert_eq!(gains["policy"][&0], -3.0);
        assert_eq!(gains["policy"][&1000], 1.5);
        assert_eq!(gains["lut"][&0], 5.5);
        let png = dir.path().join("curve.png");
        learning_curve(&csv, &png).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(
            bytes.len() > 10_000,
            "a figure with text and lines, not a blank image"
        );

        std::fs::write(&csv, "snapshot_step,controller\n0,policy\n").unwrap();
        let err = format!("{:#}", mean_gains(&csv).unwrap_err());
        assert!(err.contains("missing column `policy_version`"), "{err}");
    }
}
