//! The observation vector: which entries it holds, their names, and the `[-1, 1]` scaling
//! (docs/environment.md, "Observation").
//!
//! Per turbine, turbine by turbine, for each configured feature in order: the latest env-step value
//! ("now") and the mean of the last `W` env-step values ("avg", fewer early in an episode). The paper's
//! default is features `[ws, wd, yaw]` with `W = 25`, i.e. per turbine
//! `[ws_now, ws_avg25, wd_now, wd_avg25, yaw_now, yaw_avg25]`, 24 values for 2×2. Optional farm-level
//! means of every feature follow the per-turbine block.
//!
//! Each raw value `v` with range `[lo, hi]` is scaled as `clip(2 (v − lo)/(hi − lo) − 1, −1, 1)`.
//! Ranges: ws and wd from the config, yaw = the yaw bounds, TI `[0, 0.5]`, power `[0, P_max]`.

use serde::{Deserialize, Serialize};

/// What the agent observes (docs/environment.md, "Observation").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationConfig {
    /// Per-turbine features, in order. Default `["ws", "wd", "yaw"]`; `"ti"` and `"power"` are optional.
    pub features: Vec<Feature>,
    /// Include the latest env-step value of each feature. Default true.
    pub include_now: bool,
    /// Include the mean over the last `history_window` env-step values. Default true.
    pub include_average: bool,
    /// Length of the averaging window, env steps. Default 25.
    pub history_window: usize,
    /// Append farm-level means of every feature after the per-turbine values. Default false.
    pub farm_means: bool,
    /// Wind speed scaling range, m/s. Default [2, 25].
    pub ws_range_ms: [f64; 2],
    /// Wind direction scaling range, degrees. Default [250, 290]: the sampling range ± 5° (keep the
    /// two in step when changing either).
    pub wd_range_deg: [f64; 2],
    /// Turbulence intensity scaling range. Default [0, 0.5].
    pub ti_range: [f64; 2],
    /// Power scaling range, W. Default [0, 10 042 680] (P_max of the DTU 10 MW table,
    /// docs/physics/turbine.md).
    pub power_range_w: [f64; 2],
    /// Standard deviation of Gaussian noise added to measured wind direction, degrees. Default 0
    /// (off); the reference option is 2.
    pub wd_noise_std_deg: f64,
}

impl Default for ObservationConfig {
    fn default() -> Self {
        Self {
            features: vec![Feature::Ws, Feature::Wd, Feature::Yaw],
            include_now: true,
            include_average: true,
            history_window: 25,
            farm_means: false,
            ws_range_ms: [2.0, 25.0],
            wd_range_deg: [250.0, 290.0],
            ti_range: [0.0, 0.5],
            power_range_w: [0.0, 10_042_680.0],
            wd_noise_std_deg: 0.0,
        }
    }
}

/// A per-turbine measured quantity the observation can hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Feature {
    /// Measured wind speed `|(u, v, w)|`, m/s.
    Ws,
    /// Measured wind direction, degrees.
    Wd,
    /// Yaw misalignment, degrees.
    Yaw,
    /// Ambient turbulence intensity seen by the turbine.
    Ti,
    /// Electrical power, W.
    Power,
}

impl Feature {
    /// Number of distinct features (the length of a [`FeatureRow`]).
    pub const COUNT: usize = 5;
    /// Every feature, in [`Feature::index`] order.
    pub const ALL: [Feature; Feature::COUNT] = [
        Feature::Ws,
        Feature::Wd,
        Feature::Yaw,
        Feature::Ti,
        Feature::Power,
    ];

    /// The feature's slot in a [`FeatureRow`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The short name used in observation entry names.
    pub fn name(self) -> &'static str {
        match self {
            Feature::Ws => "ws",
            Feature::Wd => "wd",
            Feature::Yaw => "yaw",
            Feature::Ti => "ti",
            Feature::Power => "power",
        }
    }
}

/// The raw (unscaled) value of every feature for one turbine, indexed by [`Feature::index`].
pub type FeatureRow = [f64; Feature::COUNT];

/// Scales `value` from `[lo, hi]` to `[-1, 1]` and clips it there.
pub fn scale_to_unit(value: f64, [lo, hi]: [f64; 2]) -> f32 {
    (2.0 * (value - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0) as f32
}

/// The inverse of [`scale_to_unit`] (without the clipping): `lo + (s + 1)(hi − lo)/2`.
pub fn unscale_from_unit(scaled: f32, [lo, hi]: [f64; 2]) -> f64 {
    lo + (f64::from(scaled) + 1.0) * 0.5 * (hi - lo)
}

/// Which entries an observation holds and how each is scaled.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationLayout {
    features: Vec<Feature>,
    include_now: bool,
    include_average: bool,
    farm_means: bool,
    n_turbines: usize,
    ranges: [[f64; 2]; Feature::COUNT],
    names: Vec<String>,
}

impl ObservationLayout {
    /// The layout of `config` for a farm of `n_turbines` with yaw bounds `yaw_range_deg`.
    pub fn new(config: &ObservationConfig, yaw_range_deg: [f64; 2], n_turbines: usize) -> Self {
        let mut ranges = [[0.0; 2]; Feature::COUNT];
        ranges[Feature::Ws.index()] = config.ws_range_ms;
        ranges[Feature::Wd.index()] = config.wd_range_deg;
        ranges[Feature::Yaw.index()] = yaw_range_deg;
        ranges[Feature::Ti.index()] = config.ti_range;
        ranges[Feature::Power.index()] = config.power_range_w;
        let mut layout = Self {
            features: config.features.clone(),
            include_now: config.include_now,
            include_average: config.include_average,
            farm_means: config.farm_means,
            n_turbines,
            ranges,
            names: Vec::new(),
        };
        let avg = format!("avg{}", config.history_window);
        let groups = (0..n_turbines)
            .map(|i| format!("t{i}"))
            .chain(layout.farm_means.then(|| "farm".to_string()));
        for group in groups {
            for f in &layout.features {
                if layout.include_now {
                    layout.names.push(format!("{group}.{}_now", f.name()));
                }
                if layout.include_average {
                    layout.names.push(format!("{group}.{}_{avg}", f.name()));
                }
            }
        }
        layout
    }

    /// Length of the observation vector.
    pub fn dim(&self) -> usize {
        self.names.len()
    }

    /// Entry names in order: `t{i}.{feature}_now`, `t{i}.{feature}_avg{W}`, then `farm.…`.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of turbines the layout covers.
    pub fn n_turbines(&self) -> usize {
        self.n_turbines
    }

    /// The scaling range `[lo, hi]` of `feature`.
    pub fn range(&self, feature: Feature) -> [f64; 2] {
        self.ranges[feature.index()]
    }

    /// Fills `out` (length [`Self::dim`]) from the raw latest (`now`) and window-averaged (`avg`)
    /// values of each turbine. Farm means, when configured, are the turbine means of the raw values.
    ///
    /// # Panics
    /// If `now` or `avg` does not hold one row per turbine, or `out` has the wrong length.
    pub fn encode(&self, now: &[FeatureRow], avg: &[FeatureRow], out: &mut [f32]) {
        assert_eq!(now.len(), self.n_turbines, "one `now` row per turbine");
        assert_eq!(avg.len(), self.n_turbines, "one `avg` row per turbine");
        assert_eq!(out.len(), self.dim(), "observation length");
        let mut k = 0;
        let mut put = |now_row: &FeatureRow, avg_row: &FeatureRow| {
            for f in &self.features {
                let range = self.range(*f);
                if self.include_now {
                    out[k] = scale_to_unit(now_row[f.index()], range);
                    k += 1;
                }
                if self.include_average {
                    out[k] = scale_to_unit(avg_row[f.index()], range);
                    k += 1;
                }
            }
        };
        for (n, a) in now.iter().zip(avg) {
            put(n, a);
        }
        if self.farm_means {
            put(&mean_row(now), &mean_row(avg));
        }
    }
}

/// The per-feature mean over turbines.
fn mean_row(rows: &[FeatureRow]) -> FeatureRow {
    let mut mean = [0.0; Feature::COUNT];
    for row in rows {
        for (m, v) in mean.iter_mut().zip(row) {
            *m += v / rows.len() as f64;
        }
    }
    mean
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_layout() -> ObservationLayout {
        ObservationLayout::new(&ObservationConfig::default(), [-45.0, 45.0], 4)
    }

    #[test]
    fn paper_names_and_dim() {
        let layout = paper_layout();
        assert_eq!(layout.dim(), 24);
        assert_eq!(
            &layout.names()[..6],
            [
                "t0.ws_now",
                "t0.ws_avg25",
                "t0.wd_now",
                "t0.wd_avg25",
                "t0.yaw_now",
                "t0.yaw_avg25"
            ]
        );
        assert_eq!(layout.names()[23], "t3.yaw_avg25");
    }

    #[test]
    fn scaling_maps_ranges_to_unit_and_clips() {
        assert_eq!(scale_to_unit(2.0, [2.0, 25.0]), -1.0);
        assert_eq!(scale_to_unit(25.0, [2.0, 25.0]), 1.0);
        assert_eq!(scale_to_unit(270.0, [250.0, 290.0]), 0.0);
        assert_eq!(scale_to_unit(300.0, [250.0, 290.0]), 1.0);
        assert_eq!(scale_to_unit(-50.0, [-45.0, 45.0]), -1.0);
        assert!((unscale_from_unit(0.5, [-45.0, 45.0]) - 22.5).abs() < 1e-12);
    }

    #[test]
    fn encode_orders_turbine_then_feature_then_window() {
        let layout = paper_layout();
        let now: Vec<FeatureRow> = (0..4)
            .map(|i| [13.5, 270.0, 4.5 * i as f64, 0.05, 0.0])
            .collect();
        let avg: Vec<FeatureRow> = (0..4).map(|_| [2.0, 290.0, -45.0, 0.05, 0.0]).collect();
        let mut out = vec![9.0; 24];
        layout.encode(&now, &avg, &mut out);
        assert_eq!(&out[..6], [0.0, -1.0, 0.0, 1.0, 0.0, -1.0]);
        assert_eq!(out[6 + 4], 0.1);
    }

    #[test]
    fn optional_features_and_farm_means() {
        let config = ObservationConfig {
            features: vec![Feature::Power, Feature::Ti],
            include_average: false,
            farm_means: true,
            ..ObservationConfig::default()
        };
        let layout = ObservationLayout::new(&config, [-45.0, 45.0], 2);
        assert_eq!(
            layout.names(),
            [
                "t0.power_now",
                "t0.ti_now",
                "t1.power_now",
                "t1.ti_now",
                "farm.power_now",
                "farm.ti_now"
            ]
        );
        let p_max = config.power_range_w[1];
        let rows = [[0.0, 0.0, 0.0, 0.25, p_max], [0.0, 0.0, 0.0, 0.25, 0.0]];
        let mut out = vec![0.0; 6];
        layout.encode(&rows, &rows, &mut out);
        assert_eq!(out, [1.0, 0.0, -1.0, 0.0, 0.0, 0.0]);
    }
}
