//! Per-step series of an evaluation round, one file per round: `evaluation/step_<N>.series`.
//!
//! Every figure of a report is drawn from these files and `eval.csv`, never re-simulated. A file
//! holds, for every episode of the round (each controller on each case), the farm power of the
//! controlled and the baseline farm and the yaw of every turbine at every agent step, as `f32`.
//!
//! Layout (little-endian):
//!
//! | bytes | what |
//! |---|---|
//! | 8 | magic `WFSERIES` |
//! | 4 | format version (`u32`, [`SERIES_FORMAT_VERSION`]) |
//! | 8 | length `H` of the header (`u64`) |
//! | `H` | header: JSON of [`RoundHeader`] (the episodes' metadata and step counts) |
//! | … | per episode, in header order: `steps` farm powers, `steps` baseline powers, `steps × turbines` yaws (row-major: the turbines of step 0 first) |
//!
//! The paper's round (168 cases × 360 steps, 4 turbines) takes 1.5 MB per controller.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The magic bytes that open a series file.
pub const SERIES_MAGIC: &[u8; 8] = b"WFSERIES";
/// Version of the layout this build writes and reads.
pub const SERIES_FORMAT_VERSION: u32 = 1;

/// Why a series file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum SeriesError {
    /// The file could not be read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        error: std::io::Error,
    },
    /// The bytes are not a series file of this version, or its parts disagree.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// The metadata of one evaluation episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMeta {
    /// Controller ("policy", "greedy", "lut", "expert").
    pub controller: String,
    /// Case index in the evaluation grid.
    pub case_index: u32,
    /// Policy version evaluated (0 for fixed controllers).
    pub policy_version: u64,
    /// Free-stream wind speed, m/s.
    pub ws_ms: f64,
    /// Mean wind direction, degrees.
    pub wd_deg: f64,
    /// Turbulence box, e.g. `eval:0`.
    pub box_id: String,
    /// Agent steps recorded.
    pub steps: usize,
}

/// The header of a round's file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoundHeader {
    /// Environment step count of the snapshot.
    pub snapshot_step: u64,
    /// Turbines per farm.
    pub turbines: usize,
    /// Agent step length, s (step `k` ends `(k + 1) · dt_env_s` after the first action).
    pub dt_env_s: f64,
    /// The episodes, in file order.
    pub episodes: Vec<EpisodeMeta>,
}

/// One evaluation episode with its series.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSeries {
    /// What and where.
    pub meta: EpisodeMeta,
    /// Controlled farm power per step, W.
    pub farm_power_w: Vec<f32>,
    /// Baseline (zero-yaw) farm power per step, W.
    pub baseline_power_w: Vec<f32>,
    /// Yaw per step and turbine, degrees, row-major.
    pub yaw_deg: Vec<f32>,
}

impl EpisodeSeries {
    /// The % farm power gain over the baseline farm at every step (`NaN` where the baseline
    /// produces nothing).
    pub fn gain_pct(&self) -> Vec<f64> {
        self.farm_power_w
            .iter()
            .zip(&self.baseline_power_w)
            .map(|(agent, base)| {
                if *base > 0.0 {
                    100.0 * (f64::from(*agent) / f64::from(*base) - 1.0)
                } else {
                    f64::NAN
                }
            })
            .collect()
    }

    /// The yaws of turbine `turbine` over the steps, degrees.
    pub fn turbine_yaw_deg(&self, turbine: usize, turbines: usize) -> Vec<f64> {
        self.yaw_deg
            .iter()
            .skip(turbine)
            .step_by(turbines.max(1))
            .map(|y| f64::from(*y))
            .collect()
    }
}

/// One round: the header fields and its episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundSeries {
    /// Environment step count of the snapshot.
    pub snapshot_step: u64,
    /// Turbines per farm.
    pub turbines: usize,
    /// Agent step length, s.
    pub dt_env_s: f64,
    /// The episodes.
    pub episodes: Vec<EpisodeSeries>,
}

impl RoundSeries {
    /// Writes the round to `path` (through a temporary file renamed into place, so a reader
    /// never sees half a round).
    pub fn write(&self, path: &Path) -> Result<(), SeriesError> {
        let io = |error| SeriesError::Io {
            path: path.into(),
            error,
        };
        let mut episodes = Vec::with_capacity(self.episodes.len());
        for e in &self.episodes {
            let steps = e.meta.steps;
            let ok = e.farm_power_w.len() == steps
                && e.baseline_power_w.len() == steps
                && e.yaw_deg.len() == steps * self.turbines;
            if !ok {
                return Err(SeriesError::Format {
                    path: path.into(),
                    reason: format!(
                        "{} case {}: series lengths {}/{}/{} do not match {steps} steps × {} turbines",
                        e.meta.controller,
                        e.meta.case_index,
                        e.farm_power_w.len(),
                        e.baseline_power_w.len(),
                        e.yaw_deg.len(),
                        self.turbines
                    ),
                });
            }
            episodes.push(e.meta.clone());
        }
        let header = RoundHeader {
            snapshot_step: self.snapshot_step,
            turbines: self.turbines,
            dt_env_s: self.dt_env_s,
            episodes,
        };
        let header = serde_json::to_vec(&header).expect("a round header serialises");
        let mut bytes = Vec::new();
        bytes.extend_from_slice(SERIES_MAGIC);
        bytes.extend_from_slice(&SERIES_FORMAT_VERSION.to_le_bytes());
        bytes.extend_from_slice(&(header.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&header);
        for e in &self.episodes {
            for column in [&e.farm_power_w, &e.baseline_power_w, &e.yaw_deg] {
                bytes.extend(column.iter().flat_map(|v| v.to_le_bytes()));
            }
        }
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let tmp = path.with_extension("series.tmp");
        let mut file = std::fs::File::create(&tmp).map_err(io)?;
        file.write_all(&bytes).map_err(io)?;
        file.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Reads a round written by [`Self::write`], checking every length.
    pub fn read(path: &Path) -> Result<Self, SeriesError> {
        let bytes = std::fs::read(path).map_err(|error| SeriesError::Io {
            path: path.into(),
            error,
        })?;
        let bad = |reason: String| SeriesError::Format {
            path: path.into(),
            reason,
        };
        if bytes.len() < 20 || &bytes[..8] != SERIES_MAGIC {
            return Err(bad("not a series file (no WFSERIES magic)".into()));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != SERIES_FORMAT_VERSION {
            return Err(bad(format!(
                "format version {version}, this build reads {SERIES_FORMAT_VERSION}"
            )));
        }
        let header_len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes")) as usize;
        let body = bytes
            .get(20..20usize.saturating_add(header_len))
            .ok_or_else(|| bad(format!("header of {header_len} bytes runs past the end")))?;
        let header: RoundHeader = serde_json::from_slice(body)
            .map_err(|e| bad(format!("header is not valid JSON: {e}")))?;
        let mut floats = bytes[20 + header_len..].chunks_exact(4);
        let expected: usize = header
            .episodes
            .iter()
            .map(|e| e.steps * (2 + header.turbines))
            .sum();
        if floats.len() != expected || !floats.remainder().is_empty() {
            return Err(bad(format!(
                "{} bytes of series for {expected} values",
                bytes.len() - 20 - header_len
            )));
        }
        let mut take = |n: usize| -> Vec<f32> {
            floats
                .by_ref()
                .take(n)
                .map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes")))
                .collect()
        };
        let episodes = header
            .episodes
            .iter()
            .map(|meta| EpisodeSeries {
                farm_power_w: take(meta.steps),
                baseline_power_w: take(meta.steps),
                yaw_deg: take(meta.steps * header.turbines),
                meta: meta.clone(),
            })
            .collect();
        Ok(Self {
            snapshot_step: header.snapshot_step,
            turbines: header.turbines,
            dt_env_s: header.dt_env_s,
            episodes,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(controller: &str, steps: usize) -> EpisodeSeries {
        EpisodeSeries {
            meta: EpisodeMeta {
                controller: controller.into(),
                case_index: 2,
                policy_version: 1,
                ws_ms: 12.0,
                wd_deg: 275.0,
                box_id: "eval:0".into(),
                steps,
            },
            farm_power_w: (0..steps).map(|k| 1e7 + k as f32).collect(),
            baseline_power_w: vec![1e7; steps],
            yaw_deg: (0..steps * 2).map(|k| k as f32 * 0.5).collect(),
        }
    }

    #[test]
    fn a_round_round_trips_and_a_damaged_file_is_refused() {
        let dir_tmp = tempfile::tempdir().unwrap();
        let dir = dir_tmp.path().to_path_buf();
        let path = dir.join("evaluation").join("step_0.series");
        let round = RoundSeries {
            snapshot_step: 0,
            turbines: 2,
            dt_env_s: 10.0,
            episodes: vec![episode("policy", 3), episode("greedy", 5)],
        };
        round.write(&path).unwrap();
        let back = RoundSeries::read(&path).unwrap();
        assert_eq!(back, round);
        assert_eq!(
            back.episodes[1].turbine_yaw_deg(1, 2),
            vec![0.5, 1.5, 2.5, 3.5, 4.5]
        );
        assert!((back.episodes[0].gain_pct()[2] - 2e-5).abs() < 1e-9);

        let mut bytes = std::fs::read(&path).unwrap();
        bytes.pop();
        std::fs::write(&path, &bytes).unwrap();
        let error = RoundSeries::read(&path).unwrap_err().to_string();
        assert!(error.contains("bytes of series"), "{error}");
        std::fs::write(&path, b"not a series file at all").unwrap();
        assert!(RoundSeries::read(&path)
            .unwrap_err()
            .to_string()
            .contains("magic"));

        let mut short = round.clone();
        short.episodes[0].yaw_deg.pop();
        assert!(short.write(&path).is_err());
    }
}
