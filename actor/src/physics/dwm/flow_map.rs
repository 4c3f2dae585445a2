//! Flow-field snapshot: the wind speed `|(u, v, w)|` on the hub-height plane over a DWM farm at
//! its current time (ambient inflow minus all wakes, docs/physics/dwm.md, "Wind at a point"), drawn
//! to a PNG with the rotors as lines across their yawed axes.
//!
//! The picture is in the flow frame: wind from left to right, `y` (left looking downstream) up,
//! both axes in rotor diameters from the first rotor. A rotor of yaw γ faces `(−cos γ, −sin γ)`
//! upwind, so its disc is the segment `hub ± R (−sin γ, cos γ)`, labelled with its index and yaw.
//! Colours run from dark blue (slow) to yellow (free stream) over `[0.3 U, 1.1 U]`, with a colour
//! bar in m/s; text uses the shipped font (`common::fonts`).

use std::path::Path;

use plotters::prelude::*;

use super::error::DwmError;
use super::farm::DwmFarm;

/// Lower end of the colour scale as a fraction of the mean wind speed.
pub const SCALE_MIN_FRACTION: f64 = 0.3;
/// Upper end of the colour scale as a fraction of the mean wind speed.
pub const SCALE_MAX_FRACTION: f64 = 1.1;

/// Wind speeds sampled on a regular hub-height grid.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowMap {
    /// Flow-frame x of the columns, m.
    pub x_m: Vec<f64>,
    /// Flow-frame y of the rows, from the top (largest y) down, m.
    pub y_m: Vec<f64>,
    /// Wind speed, row-major (`y_m.len()` rows of `x_m.len()`), m/s.
    pub speed_ms: Vec<f64>,
}

impl FlowMap {
    /// Samples `farm` on a grid of spacing `cell_m`, from 2D upstream of the first rotor to 8D past
    /// the last and 2.5D beside the outermost rotors.
    pub fn sample(farm: &DwmFarm, cell_m: f64) -> Self {
        let d = farm.turbine().diameter_m;
        let hubs = farm.hubs_m();
        let fold =
            |c: usize, init: f64, f: fn(f64, f64) -> f64| hubs.iter().fold(init, |m, h| f(m, h[c]));
        let (x0, x1) = (
            fold(0, f64::INFINITY, f64::min) - 2.0 * d,
            fold(0, f64::NEG_INFINITY, f64::max) + 8.0 * d,
        );
        let (y0, y1) = (
            fold(1, f64::INFINITY, f64::min) - 2.5 * d,
            fold(1, f64::NEG_INFINITY, f64::max) + 2.5 * d,
        );
        let nx = ((x1 - x0) / cell_m).ceil() as usize;
        let ny = ((y1 - y0) / cell_m).ceil() as usize;
        let x_m: Vec<f64> = (0..nx).map(|i| x0 + (i as f64 + 0.5) * cell_m).collect();
        let y_m: Vec<f64> = (0..ny).map(|j| y1 - (j as f64 + 0.5) * cell_m).collect();
        let z = farm.turbine().hub_height_m;
        let mut speed_ms = Vec::with_capacity(nx * ny);
        for &y in &y_m {
            for &x in &x_m {
                let [u, v, w] = farm.wind_at_ms([x, y, z]);
                speed_ms.push((u * u + v * v + w * w).sqrt());
            }
        }
        Self { x_m, y_m, speed_ms }
    }

    /// Draws the map with `farm`'s rotors to `path`, `pixels_per_cell` pixels per grid cell, with
    /// the caption `title`, axes in rotor diameters and a colour bar.
    pub fn draw_png(
        &self,
        farm: &DwmFarm,
        pixels_per_cell: u32,
        title: &str,
        path: &Path,
    ) -> Result<(), DwmError> {
        let (nx, ny) = (self.x_m.len(), self.y_m.len());
        if nx == 0 || ny == 0 {
            return Err(DwmError::EmptyFlowMap);
        }
        let drawing = |e: &dyn std::fmt::Display| DwmError::Drawing {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        common::fonts::register_with_plotters().map_err(|e| drawing(&e))?;
        let font = common::fonts::SANS_SERIF;
        let scale = pixels_per_cell.max(1);
        let (map_w, map_h) = (nx as u32 * scale, ny as u32 * scale);
        let (left, bottom, top, bar) = (70, 55, 40, 110);
        let root = BitMapBackend::new(path, (left + map_w + bar, top + map_h + bottom))
            .into_drawing_area();
        root.fill(&WHITE).map_err(|e| drawing(&e))?;
        let (plot, legend) = root.split_horizontally(left + map_w + 10);
        let d = farm.turbine().diameter_m;
        let origin = farm.hubs_m()[0];
        let cell_m = self.x_m.get(1).map_or(1.0, |x1| x1 - self.x_m[0]);
        let in_d = |x: f64, at: f64| (x - at) / d;
        let x_range = in_d(self.x_m[0] - 0.5 * cell_m, origin[0])
            ..in_d(self.x_m[nx - 1] + 0.5 * cell_m, origin[0]);
        let y_range = in_d(self.y_m[ny - 1] - 0.5 * cell_m, origin[1])
            ..in_d(self.y_m[0] + 0.5 * cell_m, origin[1]);
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, (font, 15))
            .margin_right(10)
            .x_label_area_size(bottom as i32 - 10)
            .y_label_area_size(left as i32 - 10)
            .build_cartesian_2d(x_range, y_range)
            .map_err(|e| drawing(&e))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x / D (downstream)")
            .y_desc("y / D")
            .label_style((font, 14))
            .draw()
            .map_err(|e| drawing(&e))?;
        let ws = farm.ws_ms();
        let (lo, hi) = (SCALE_MIN_FRACTION * ws, SCALE_MAX_FRACTION * ws);
        let half = 0.5 * cell_m / d;
        let cells = self
            .y_m
            .iter()
            .enumerate()
            .flat_map(|(j, &y)| self.x_m.iter().enumerate().map(move |(i, &x)| (i, j, x, y)));
        chart
            .draw_series(cells.map(|(i, j, x, y)| {
                let (cx, cy) = (in_d(x, origin[0]), in_d(y, origin[1]));
                let colour = colour_map((self.speed_ms[j * nx + i] - lo) / (hi - lo));
                Rectangle::new(
                    [(cx - half, cy - half), (cx + half, cy + half)],
                    colour.filled(),
                )
            }))
            .map_err(|e| drawing(&e))?;
        let radius = farm.turbine().radius_m() / d;
        for (i, hub) in farm.hubs_m().iter().enumerate() {
            let yaw = farm.yaw_deg(i);
            let (s, c) = yaw.to_radians().sin_cos();
            let (hx, hy) = (in_d(hub[0], origin[0]), in_d(hub[1], origin[1]));
            let ends = vec![
                (hx + radius * s, hy - radius * c),
                (hx - radius * s, hy + radius * c),
            ];
            chart
                .draw_series(std::iter::once(PathElement::new(
                    ends,
                    BLACK.stroke_width(3),
                )))
                .map_err(|e| drawing(&e))?;
            let label = format!("T{i} {yaw:+.1}°");
            chart
                .draw_series(std::iter::once(Text::new(
                    label,
                    (hx - 0.35, hy + radius + 0.25),
                    (font, 14).into_font().color(&BLACK),
                )))
                .map_err(|e| drawing(&e))?;
        }
        draw_colour_bar(&legend, (lo, hi), top, map_h).map_err(|e| drawing(&e))?;
        root.present().map_err(|e| drawing(&e))?;
        Ok(())
    }
}

/// The colour bar beside the map: the scale from `lo` to `hi` m/s, `height` pixels tall from
/// `top`.
fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    (lo, hi): (f64, f64),
    top: u32,
    height: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let font = common::fonts::SANS_SERIF;
    let (x0, x1) = (5, 25);
    let rows = height.max(1);
    for r in 0..rows {
        let t = 1.0 - f64::from(r) / f64::from(rows);
        let y = (top + r) as i32;
        area.draw(&Rectangle::new(
            [(x0, y), (x1, y + 1)],
            colour_map(t).filled(),
        ))?;
    }
    for k in 0..=4 {
        let t = f64::from(k) / 4.0;
        let y = (top as f64 + (1.0 - t) * f64::from(rows)) as i32;
        let label = format!("{:.1}", lo + t * (hi - lo));
        area.draw(&Text::new(label, (x1 + 5, y - 7), (font, 13).into_font()))?;
    }
    area.draw(&Text::new(
        "m/s",
        (x0, top as i32 - 22),
        (font, 13).into_font(),
    ))?;
    Ok(())
}

/// A perceptually ordered colour for `t` in [0, 1] (clamped): dark blue, teal, green, yellow.
pub fn colour_map(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let pos = t.clamp(0.0, 1.0) * (ANCHORS.len() - 1) as f64;
    let k = (pos as usize).min(ANCHORS.len() - 2);
    let w = pos - k as f64;
    let (a, b) = (ANCHORS[k], ANCHORS[k + 1]);
    let mix = |p: f64, q: f64| (p + w * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_map_runs_from_dark_to_bright() {
        assert_eq!(colour_map(-1.0), RGBColor(68, 1, 84));
        assert_eq!(colour_map(2.0), RGBColor(253, 231, 37));
        let brightness = |c: RGBColor| c.0 as u32 + c.1 as u32 + c.2 as u32;
        assert!(brightness(colour_map(0.3)) < brightness(colour_map(0.7)));
    }
}
