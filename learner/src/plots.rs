//! Figures of a run, drawn as SVG (text stays text, no font files needed).
//!
//! * the learning curve: mean evaluation gain (%) of the policy over the evaluation grid at each
//!   snapshot (the paper's heat-map row for one pretraining level), with every reference
//!   controller's mean gain as a dashed horizontal line (the paper's LUT tick).

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use plotters::prelude::*;

/// Mean gain per (controller, snapshot step) from an `eval.csv`.
pub fn mean_gains(eval_csv: &Path) -> anyhow::Result<BTreeMap<String, BTreeMap<u64, f64>>> {
    let text = std::fs::read_to_string(eval_csv)
        .with_context(|| format!("reading {}", eval_csv.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .context("eval.csv is empty")?
        .split(',')
        .collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .with_context(|| format!("{}: no column {name}", eval_csv.display()))
    };
    let (step_col, controller_col, gain_col) = (
        column("snapshot_step")?,
        column("controller")?,
        column("gain_pct")?,
    );
    let mut sums: BTreeMap<String, BTreeMap<u64, (f64, usize)>> = BTreeMap::new();
    for (number, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        let field = |i: usize| {
            fields.get(i).with_context(|| {
                format!("{} line {}: too few fields", eval_csv.display(), number + 2)
            })
        };
        let step: u64 = field(step_col)?
            .parse()
            .with_context(|| format!("line {}: snapshot_step", number + 2))?;
        let gain: f64 = field(gain_col)?
            .parse()
            .with_context(|| format!("line {}: gain_pct", number + 2))?;
        let entry = sums
            .entry(field(controller_col)?.to_string())
            .or_default()
            .entry(step)
            .or_insert((0.0, 0));
        entry.0 += gain;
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

/// Draws the learning curve of `eval_csv` into `out` (SVG).
pub fn learning_curve(eval_csv: &Path, out: &Path) -> anyhow::Result<()> {
    let gains = mean_gains(eval_csv)?;
    let policy = gains.get("policy").cloned().unwrap_or_default();
    let references: Vec<(&String, f64)> = gains
        .iter()
        .filter(|(c, _)| c.as_str() != "policy")
        .filter_map(|(c, steps)| steps.values().next().map(|g| (c, *g)))
        .collect();
    let values: Vec<f64> = policy
        .values()
        .copied()
        .chain(references.iter().map(|r| r.1))
        .collect();
    let (lo, hi) = values
        .iter()
        .fold((0.0f64, 0.0f64), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    let pad = ((hi - lo) * 0.1).max(0.5);
    let max_step = policy.keys().copied().max().unwrap_or(0).max(1);
    let root = SVGBackend::new(out, (800, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Mean farm power gain vs the baseline farm",
            ("sans-serif", 22),
        )
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0u64..max_step, (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc("gain (%)")
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            policy.iter().map(|(s, g)| (*s, *g)),
            BLUE.stroke_width(2),
        ))?
        .label("SAC policy")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart.draw_series(
        policy
            .iter()
            .map(|(s, g)| Circle::new((*s, *g), 4, BLUE.filled())),
    )?;
    let palette = [RED, GREEN, MAGENTA, BLACK];
    for ((name, gain), color) in references.iter().zip(palette.iter().cycle()) {
        let color = *color;
        chart
            .draw_series(DashedLineSeries::new(
                [(0, *gain), (max_step, *gain)],
                8,
                6,
                color.stroke_width(2),
            ))?
            .label(format!("{name} ({gain:+.2} %)"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learning_curve_reads_eval_rows_and_draws_svg() {
        let dir = std::env::temp_dir().join(format!("plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("eval.csv");
        std::fs::write(
            &csv,
            "snapshot_step,controller,gain_pct\n0,policy,-2.0\n0,policy,-4.0\n0,lut,5.5\n1000,policy,1.5\n",
        )
        .unwrap();
        let gains = mean_gains(&csv).unwrap();
        assert_eq!(gains["policy"][&0], -3.0);
        assert_eq!(gains["policy"][&1000], 1.5);
        assert_eq!(gains["lut"][&0], 5.5);
        let svg = dir.join("curve.svg");
        learning_curve(&csv, &svg).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.starts_with("<svg") && text.contains("SAC policy") && text.contains("lut"));
        std::fs::remove_dir_all(dir).unwrap();
    }
}
