//! The `[study]` table of a run config: which pretraining levels and seeds `learner study` runs,
//! and what the report at its end shows.
//!
//! ```toml
//! [study]
//! demo_episodes = [0, 10, 50, 200]   # the paper's None, Small, Medium, Large
//! seeds = [1, 2, 3, 4, 5]
//! [study.report]
//! case_ws_ms = 12.0                  # the single case of the time-series figures
//! case_wd_deg = 275.0
//! case_box = 0
//! flow_time_s = 3000.0               # time of the flow-field snapshot
//! boxplot_steps = [0, 250000, 500000]
//! ```

use serde::{Deserialize, Serialize};

/// The levels × seeds of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StudyConfig {
    /// Expert demonstration episodes of each pretraining level. Default `[0, 10, 50, 200]`.
    pub demo_episodes: Vec<u64>,
    /// Run seeds. Default `[1, 2, 3, 4, 5]`.
    pub seeds: Vec<u64>,
    /// What the report shows.
    pub report: ReportConfig,
}

impl Default for StudyConfig {
    fn default() -> Self {
        Self {
            demo_episodes: vec![0, 10, 50, 200],
            seeds: vec![1, 2, 3, 4, 5],
            report: ReportConfig::default(),
        }
    }
}

/// Choices of the report's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportConfig {
    /// Wind speed of the single case of `case_timeseries.png`, `case_mean_std.png` and
    /// `flow.png`, m/s (the grid's nearest). Default 12 (the paper's first figure).
    pub case_ws_ms: f64,
    /// Wind direction of that case, degrees (the grid's nearest). Default 275.
    pub case_wd_deg: f64,
    /// Evaluation box of `case_timeseries.png` and `flow.png`. Default 0.
    pub case_box: usize,
    /// Time of the flow-field snapshot after the first action, s (clamped to the episode).
    /// Default 3000 (the paper's).
    pub flow_time_s: f64,
    /// Snapshots of `boxplots.png` (the nearest evaluated ones); empty = the first, middle and
    /// last snapshot. Default empty.
    pub boxplot_steps: Vec<u64>,
}

impl Default for ReportConfig {
    fn default() -> Self {
        Self {
            case_ws_ms: 12.0,
            case_wd_deg: 275.0,
            case_box: 0,
            flow_time_s: 3000.0,
            boxplot_steps: Vec::new(),
        }
    }
}

impl StudyConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let fail = |f: &str, r: &str| Err((format!("study.{f}"), r.to_string()));
        if self.demo_episodes.is_empty() {
            return fail("demo_episodes", "needs at least one level");
        }
        if self.seeds.is_empty() {
            return fail("seeds", "needs at least one seed");
        }
        let unique =
            |v: &[u64]| v.iter().collect::<std::collections::HashSet<_>>().len() == v.len();
        if !unique(&self.demo_episodes) {
            return fail("demo_episodes", "levels must differ");
        }
        if !unique(&self.seeds) {
            return fail("seeds", "seeds must differ");
        }
        if !(self.report.flow_time_s.is_finite() && self.report.flow_time_s > 0.0) {
            return fail("report.flow_time_s", "must be a positive number of seconds");
        }
        Ok(())
    }
}
