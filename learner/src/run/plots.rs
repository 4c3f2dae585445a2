//! Figures of a run, written as SVG by hand (text stays text, no font files needed).
//!
//! * the learning curve: mean evaluation gain (%) of the policy over the evaluation grid at each
//!   snapshot (the paper's heat-map row for one pretraining level), with every reference
//!   controller's mean gain as a dashed horizontal line (the paper's LUT tick).

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;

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

/// Figure size and margins, SVG user units.
const WIDTH: f64 = 800.0;
const HEIGHT: f64 = 480.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 200.0;
const TOP: f64 = 50.0;
const BOTTOM: f64 = 60.0;
/// Colours of the reference controllers' lines.
const REFERENCE_COLOURS: [&str; 4] = ["#d62728", "#2ca02c", "#9467bd", "#000000"];

/// Draws the learning curve of `eval_csv` into `out`. The SVG is written directly (its text is
/// laid out by the viewer), so no font file is needed on the machine that draws it.
pub fn learning_curve(eval_csv: &Path, out: &Path) -> anyhow::Result<()> {
    let gains = mean_gains(eval_csv)?;
    let policy = gains.get("policy").cloned().unwrap_or_default();
    let references: Vec<(&String, f64)> = gains
        .iter()
        .filter(|(c, _)| c.as_str() != "policy")
        .filter_map(|(c, steps)| steps.values().next().map(|g| (c, *g)))
        .collect();
    let values = policy
        .values()
        .copied()
        .chain(references.iter().map(|r| r.1));
    let (lo, hi) = values.fold((0.0f64, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = ((hi - lo) * 0.1).max(0.5);
    let (y_lo, y_hi) = (lo - pad, hi + pad);
    let max_step = policy.keys().copied().max().unwrap_or(0).max(1) as f64;
    let px = |step: f64| LEFT + (WIDTH - LEFT - RIGHT) * step / max_step;
    let py = |gain: f64| TOP + (HEIGHT - TOP - BOTTOM) * (y_hi - gain) / (y_hi - y_lo);

    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{HEIGHT}\" \
         font-family=\"sans-serif\" font-size=\"13\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"28\" font-size=\"18\" text-anchor=\"middle\">Mean farm power gain vs the baseline farm</text>\n",
        (LEFT + WIDTH - RIGHT) / 2.0
    );
    let (x0, x1, y0, y1) = (px(0.0), px(max_step), py(y_lo), py(y_hi));
    svg += &format!(
        "<rect x=\"{x0}\" y=\"{y1}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n",
        x1 - x0,
        y0 - y1
    );
    for k in 0..=4 {
        let gain = y_lo + (y_hi - y_lo) * k as f64 / 4.0;
        let step = max_step * k as f64 / 4.0;
        svg += &format!(
            "<line x1=\"{x0}\" x2=\"{x1}\" y1=\"{0}\" y2=\"{0}\" stroke=\"#ddd\"/>\n\
             <text x=\"{1}\" y=\"{2}\" text-anchor=\"end\">{gain:.1}</text>\n\
             <text x=\"{3}\" y=\"{4}\" text-anchor=\"middle\">{step:.0}</text>\n",
            py(gain),
            x0 - 6.0,
            py(gain) + 4.0,
            px(step),
            y0 + 18.0
        );
    }
    svg += &format!(
        "<line x1=\"{x0}\" x2=\"{x1}\" y1=\"{0}\" y2=\"{0}\" stroke=\"#888\"/>\n\
         <text x=\"{1}\" y=\"{2}\" text-anchor=\"middle\">environment steps</text>\n\
         <text transform=\"translate(18 {3}) rotate(-90)\" text-anchor=\"middle\">gain (%)</text>\n",
        py(0.0),
        (x0 + x1) / 2.0,
        HEIGHT - 15.0,
        (y0 + y1) / 2.0
    );
    let points: Vec<String> = policy
        .iter()
        .map(|(s, g)| format!("{:.1},{:.1}", px(*s as f64), py(*g)))
        .collect();
    svg += &format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"2\"/>\n",
        points.join(" ")
    );
    for (s, g) in &policy {
        svg += &format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"#1f77b4\"/>\n",
            px(*s as f64),
            py(*g)
        );
    }
    let legend_x = x1 + 15.0;
    svg += &format!("<line x1=\"{legend_x}\" x2=\"{}\" y1=\"{TOP}\" y2=\"{TOP}\" stroke=\"#1f77b4\" stroke-width=\"2\"/>\n<text x=\"{}\" y=\"{}\">SAC policy</text>\n", legend_x + 20.0, legend_x + 26.0, TOP + 4.0);
    for (k, ((name, gain), colour)) in references
        .iter()
        .zip(REFERENCE_COLOURS.iter().cycle())
        .enumerate()
    {
        let ly = TOP + 22.0 * (k + 1) as f64;
        svg += &format!(
            "<line x1=\"{x0}\" x2=\"{x1}\" y1=\"{0:.1}\" y2=\"{0:.1}\" stroke=\"{colour}\" stroke-width=\"2\" stroke-dasharray=\"8 6\"/>\n\
             <line x1=\"{legend_x}\" x2=\"{1}\" y1=\"{ly}\" y2=\"{ly}\" stroke=\"{colour}\" stroke-width=\"2\" stroke-dasharray=\"8 6\"/>\n\
             <text x=\"{2}\" y=\"{3}\">{name} ({gain:+.2} %)</text>\n",
            py(*gain),
            legend_x + 20.0,
            legend_x + 26.0,
            ly + 4.0
        );
    }
    svg += "</svg>\n";
    std::fs::write(out, svg).with_context(|| format!("writing {}", out.display()))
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
