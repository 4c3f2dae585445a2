//! Flow-field snapshot: the wind speed `|(u, v, w)|` on the hub-height plane over a DWM farm at
//! its current time (ambient inflow minus all wakes, docs/physics/dwm.md, "Wind at a point"), drawn
//! to a PNG with the rotors as lines across their yawed axes.
//!
//! The picture is in the flow frame: wind from left to right, `y` (left looking downstream) up.
//! A rotor of yaw γ faces `(−cos γ, −sin γ)` upwind, so its disc is the segment
//! `hub ± R (−sin γ, cos γ)`. Colours run from dark blue (slow) to yellow (free stream) over
//! `[0.3 U, 1.1 U]`; there is no text, so no font is needed.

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

    /// Draws the map at `pixels_per_cell` pixels per grid cell with `farm`'s rotors to `path`.
    pub fn draw_png(
        &self,
        farm: &DwmFarm,
        pixels_per_cell: u32,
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
        let scale = pixels_per_cell.max(1);
        let (width, height) = (nx as u32 * scale, ny as u32 * scale);
        let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
        let ws = farm.ws_ms();
        let (lo, hi) = (SCALE_MIN_FRACTION * ws, SCALE_MAX_FRACTION * ws);
        for j in 0..ny {
            for i in 0..nx {
                let colour = colour_map((self.speed_ms[j * nx + i] - lo) / (hi - lo));
                let corner =
                    |i: usize, j: usize| ((i as u32 * scale) as i32, (j as u32 * scale) as i32);
                root.draw(&Rectangle::new(
                    [corner(i, j), corner(i + 1, j + 1)],
                    colour.filled(),
                ))
                .map_err(|e| drawing(&e))?;
            }
        }
        let cell_m = self.x_m.get(1).map_or(1.0, |x1| x1 - self.x_m[0]);
        let to_px = |x: f64, y: f64| {
            let px = (x - self.x_m[0] + 0.5 * cell_m) / cell_m * scale as f64;
            let py = (self.y_m[0] + 0.5 * cell_m - y) / cell_m * scale as f64;
            (px.round() as i32, py.round() as i32)
        };
        let radius_m = farm.turbine().radius_m();
        for (i, hub) in farm.hubs_m().iter().enumerate() {
            let (s, c) = farm.yaw_deg(i).to_radians().sin_cos();
            let ends = [
                to_px(hub[0] + radius_m * s, hub[1] - radius_m * c),
                to_px(hub[0] - radius_m * s, hub[1] + radius_m * c),
            ];
            root.draw(&PathElement::new(
                ends.to_vec(),
                BLACK.stroke_width(3 * scale),
            ))
            .map_err(|e| drawing(&e))?;
        }
        root.present().map_err(|e| drawing(&e))?;
        Ok(())
    }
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
