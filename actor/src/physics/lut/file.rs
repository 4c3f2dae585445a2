//! The CSV format of yaw look-up tables, written by [`YawLut::write_csv`] and read by
//! [`YawLut::read_csv`]:
//!
//! ```text
//! # windfarm-rl yaw look-up table, format 1
//! # turbines = 4
//! # ti = 0.05
//! # ws_ms = 4, 1, 22        (start, step, count)
//! # wd_deg = 0, 1, 360
//! # east_m = 0, 891.5, 0, 891.5
//! # north_m = 0, 0, 891.5, 891.5
//! ws_ms,wd_deg,yaw_0_deg,yaw_1_deg,yaw_2_deg,yaw_3_deg
//! 4,0,0,0,0,0
//! ...
//! ```
//!
//! A row is a [`GridPoint`] and one [`TurbineYaw`] per turbine. The rows run speed-major (all directions of the first speed, then the next speed) and must hit
//! the grid points in that order; anything else is reported with its line and field.
//! Grid axes are `start, step, count`; `east_m`/`north_m` record the layout the table was built
//! for, which [`YawLut::check_layout`] compares with the farm that uses it.

use std::path::Path;

use common::csv_rows::{self, display, finite, CsvError, RowWriter};
use serde::{Deserialize, Serialize};

use super::{Axis, LutError, LutGrid, YawLut};
use crate::physics::layout::Layout;

const FORMAT_LINE: &str = "windfarm-rl yaw look-up table, format 1";

/// The grid point that a row of the table holds the yaws of.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct GridPoint {
    /// Wind speed, m/s.
    #[serde(serialize_with = "display", deserialize_with = "finite")]
    pub ws_ms: f64,
    /// Wind direction, degrees.
    #[serde(serialize_with = "display", deserialize_with = "finite")]
    pub wd_deg: f64,
}

/// The yaw of one turbine at a grid point (column `yaw_<turbine>_deg`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TurbineYaw {
    /// Yaw offset, degrees.
    #[serde(
        rename = "yaw_{}_deg",
        serialize_with = "display",
        deserialize_with = "finite"
    )]
    pub yaw_deg: f64,
}

/// One row of the table file: a grid point and the yaw of every turbine.
pub type LutRow = (GridPoint, Vec<TurbineYaw>);

/// The header of a table for `turbines` turbines.
fn columns(turbines: usize) -> Vec<String> {
    let row: LutRow = (GridPoint::default(), vec![TurbineYaw::default(); turbines]);
    csv_rows::columns(&row).expect("a grid point and per-turbine structs have a header")
}

impl YawLut {
    /// The table in the CSV format of this module.
    pub fn to_csv(&self) -> String {
        let list = |v: &[f64]| v.iter().map(f64::to_string).collect::<Vec<_>>().join(", ");
        let axis = |a: &Axis| format!("{}, {}, {}", a.start, a.step, a.count);
        let comments = format!(
            "# {FORMAT_LINE}\n# turbines = {}\n# ti = {}\n# ws_ms = {}\n# wd_deg = {}\n# east_m = {}\n# north_m = {}\n",
            self.turbines(),
            self.grid.ti,
            axis(&self.grid.ws_ms),
            axis(&self.grid.wd_deg),
            list(&self.layout.east_m),
            list(&self.layout.north_m),
        );
        let mut writer = RowWriter::new(
            comments.into_bytes(),
            "look-up table",
            &columns(self.turbines()),
        )
        .expect("writing to memory");
        for i_ws in 0..self.grid.ws_ms.count {
            for i_wd in 0..self.grid.wd_deg.count {
                let point = GridPoint {
                    ws_ms: self.grid.ws_ms.value(i_ws),
                    wd_deg: self.grid.wd_deg.value(i_wd),
                };
                let yaws = self
                    .at_grid(i_ws, i_wd)
                    .iter()
                    .map(|&yaw_deg| TurbineYaw { yaw_deg });
                writer
                    .row(&(point, yaws.collect::<Vec<_>>()))
                    .expect("rows of the header's width, written to memory");
            }
        }
        let bytes = writer.into_inner().expect("writing to memory");
        String::from_utf8(bytes).expect("the table is UTF-8")
    }

    /// Writes the table to `path`.
    pub fn write_csv(&self, path: &Path) -> Result<(), LutError> {
        std::fs::write(path, self.to_csv()).map_err(|error| LutError::Write {
            path: path.display().to_string(),
            error,
        })
    }

    /// Reads a table written by [`YawLut::write_csv`].
    pub fn read_csv(path: &Path) -> Result<Self, LutError> {
        let source_name = path.display().to_string();
        Self::parse_csv(&source_name, &csv_rows::read_text(path)?)
    }

    /// Parses the CSV text of a table; `source_name` labels errors.
    pub fn parse_csv(source_name: &str, text: &str) -> Result<Self, LutError> {
        let header = |reason: String| LutError::Header {
            source_name: source_name.to_string(),
            reason,
        };
        let comments: Vec<(usize, String)> = text
            .lines()
            .enumerate()
            .map_while(|(i, l)| {
                l.trim()
                    .strip_prefix('#')
                    .map(|c| (i + 1, c.trim().to_string()))
            })
            .collect();
        if comments.first().map(|(_, c)| c.as_str()) != Some(FORMAT_LINE) {
            return Err(header(format!("the first line must be `# {FORMAT_LINE}`")));
        }
        let field = |key: &str| -> Result<(usize, Vec<f64>), LutError> {
            let (line, value) = comments
                .iter()
                .find_map(|(line, c)| {
                    let (k, v) = c.split_once('=')?;
                    (k.trim() == key).then_some((*line, v))
                })
                .ok_or_else(|| header(format!("missing `# {key} = ...`")))?;
            let numbers = value
                .split(',')
                .map(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
                .collect::<Option<Vec<f64>>>()
                .ok_or_else(|| {
                    header(format!(
                        "line {line}: `{key}` must be a list of finite numbers"
                    ))
                })?;
            Ok((line, numbers))
        };
        let scalar = |key: &str| -> Result<f64, LutError> {
            match field(key)? {
                (_, v) if v.len() == 1 => Ok(v[0]),
                (line, _) => Err(header(format!("line {line}: `{key}` must be one number"))),
            }
        };
        let axis = |key: &str| -> Result<Axis, LutError> {
            match field(key)? {
                (_, v) if v.len() == 3 && v[2] >= 1.0 && v[2].fract() == 0.0 => Ok(Axis {
                    start: v[0],
                    step: v[1],
                    count: v[2] as usize,
                }),
                (line, _) => Err(header(format!(
                    "line {line}: `{key}` must be `start, step, count`"
                ))),
            }
        };
        let turbines = scalar("turbines")?;
        if !(turbines >= 1.0 && turbines.fract() == 0.0) {
            return Err(header(format!(
                "`turbines` must be a positive integer, got {turbines}"
            )));
        }
        let turbines = turbines as usize;
        let grid = LutGrid {
            ws_ms: axis("ws_ms")?,
            wd_deg: axis("wd_deg")?,
            ti: scalar("ti")?,
        };
        grid.validate().map_err(|e| header(e.to_string()))?;
        let layout = Layout::new(field("east_m")?.1, field("north_m")?.1)
            .map_err(|e| header(e.to_string()))?;
        if layout.len() != turbines {
            return Err(header(format!(
                "{turbines} turbines but {} positions",
                layout.len()
            )));
        }
        let table = csv_rows::parse_exact::<LutRow>(source_name, text, &columns(turbines))?;
        let row_error = |line: u64, field: &str, reason: String| {
            LutError::Csv(CsvError::Field {
                source_name: source_name.to_string(),
                line,
                field: field.into(),
                reason,
            })
        };
        if table.rows.len() != grid.points() {
            let line = table
                .rows
                .last()
                .map_or(comments.len() as u64 + 1, |r| r.line);
            return Err(row_error(
                line,
                "row",
                format!(
                    "{} rows where the grid has {}",
                    table.rows.len(),
                    grid.points()
                ),
            ));
        }
        let mut yaw_deg = Vec::with_capacity(grid.points() * turbines);
        for (index, row) in table.rows.iter().enumerate() {
            let (point, yaws) = &row.value;
            let expected = [
                grid.ws_ms.value(index / grid.wd_deg.count),
                grid.wd_deg.value(index % grid.wd_deg.count),
            ];
            let values = [point.ws_ms, point.wd_deg];
            for (k, name) in ["ws_ms", "wd_deg"].iter().enumerate() {
                if (values[k] - expected[k]).abs() > 1e-9 * expected[k].abs().max(1.0) {
                    return Err(row_error(
                        row.line,
                        name,
                        format!("{} where the grid expects {}", values[k], expected[k]),
                    ));
                }
            }
            yaw_deg.extend(yaws.iter().map(|y| y.yaw_deg));
        }
        Ok(Self {
            grid,
            layout,
            yaw_deg,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::small_lut;
    use super::*;

    #[test]
    fn csv_round_trip_and_corrupt_files() {
        let lut = small_lut();
        let text = lut.to_csv();
        assert_eq!(YawLut::parse_csv("t.csv", &text).unwrap(), lut);
        lut.check_layout(&lut.layout).unwrap();
        assert!(lut
            .check_layout(&Layout::grid(2, 1, 5.0, 5.0, 178.3).unwrap())
            .is_err());

        let missing_row: String = text
            .lines()
            .filter(|l| !l.starts_with("10,5,"))
            .map(|l| format!("{l}\n"))
            .collect();
        let err = YawLut::parse_csv("t.csv", &missing_row)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("t.csv: line"), "{err}");
        let bad_value = text.replacen("\n9,0,", "\n9,0,x", 1);
        let err = YawLut::parse_csv("t.csv", &bad_value)
            .unwrap_err()
            .to_string();
        assert!(err.contains("field `yaw_0_deg`"), "{err}");
        let bad_header = text.replace("# turbines = 4", "# turbines = 3");
        assert!(YawLut::parse_csv("t.csv", &bad_header).is_err());
        let err = YawLut::parse_csv("t.csv", "ws_ms,wd_deg\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("header"), "{err}");
    }
}
