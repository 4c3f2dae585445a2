//! Measurement histories of the environment (docs/environment.md, "Step" 3, "Observation").
//!
//! Each environment step contributes one record per turbine, the mean of its sub-step samples, and
//! one pair of farm powers (agent, baseline). The observation's "now" value is the latest record, its
//! "avg" value the mean of the last `W` records (fewer early in an episode); the reward uses the
//! last `K` farm-power pairs.

use std::collections::VecDeque;

use common::observation::{Feature, FeatureRow};

/// Accumulates sub-step samples into one env-step record.
#[derive(Debug, Clone)]
pub struct SubstepAverager {
    sum: Vec<FeatureRow>,
    agent_power_w: f64,
    baseline_power_w: f64,
    count: usize,
}

impl SubstepAverager {
    /// An empty averager for `n_turbines`.
    pub fn new(n_turbines: usize) -> Self {
        Self {
            sum: vec![[0.0; Feature::COUNT]; n_turbines],
            agent_power_w: 0.0,
            baseline_power_w: 0.0,
            count: 0,
        }
    }

    /// Adds one sub-step: the agent's per-turbine feature values and both farm powers.
    pub fn add(&mut self, rows: impl Iterator<Item = FeatureRow>, agent_w: f64, baseline_w: f64) {
        for (sum, row) in self.sum.iter_mut().zip(rows) {
            sum.iter_mut().zip(row).for_each(|(s, v)| *s += v);
        }
        self.agent_power_w += agent_w;
        self.baseline_power_w += baseline_w;
        self.count += 1;
    }

    /// Writes the sub-step means into `rows` and returns the mean farm powers `(agent, baseline)`;
    /// the averager is empty again afterwards.
    ///
    /// # Panics
    /// If no sub-step was added.
    pub fn take(&mut self, rows: &mut [FeatureRow]) -> (f64, f64) {
        assert!(self.count > 0, "an env step needs at least one sub-step");
        let n = self.count as f64;
        for (out, sum) in rows.iter_mut().zip(&mut self.sum) {
            for (o, s) in out.iter_mut().zip(sum.iter_mut()) {
                *o = *s / n;
                *s = 0.0;
            }
        }
        let powers = (self.agent_power_w / n, self.baseline_power_w / n);
        (self.agent_power_w, self.baseline_power_w, self.count) = (0.0, 0.0, 0);
        powers
    }
}

/// The last env-step records of every turbine and of both farm powers.
#[derive(Debug, Clone)]
pub struct History {
    window: usize,
    reward_window: usize,
    records: VecDeque<Vec<FeatureRow>>,
    farm_powers_w: VecDeque<(f64, f64)>,
}

impl History {
    /// Empty histories averaging over `window` records, with `reward_window` farm-power pairs.
    pub fn new(window: usize, reward_window: usize) -> Self {
        Self {
            window,
            reward_window,
            records: VecDeque::with_capacity(window + 1),
            farm_powers_w: VecDeque::with_capacity(reward_window + 1),
        }
    }

    /// Pushes one env step's per-turbine record and farm powers `(agent, baseline)`.
    pub fn push(&mut self, rows: &[FeatureRow], farm_powers_w: (f64, f64)) {
        let mut record = if self.records.len() == self.window {
            self.records.pop_front().expect("window ≥ 1")
        } else {
            Vec::with_capacity(rows.len())
        };
        record.clear();
        record.extend_from_slice(rows);
        self.records.push_back(record);
        if self.farm_powers_w.len() == self.reward_window {
            self.farm_powers_w.pop_front();
        }
        self.farm_powers_w.push_back(farm_powers_w);
    }

    /// The latest record of every turbine.
    ///
    /// # Panics
    /// If nothing was pushed.
    pub fn now(&self) -> &[FeatureRow] {
        self.records.back().expect("history is filled at reset")
    }

    /// Writes the mean of the stored records (at most `window`) into `out`, per turbine.
    pub fn average_into(&self, out: &mut [FeatureRow]) {
        let n = self.records.len() as f64;
        out.iter_mut().for_each(|row| *row = [0.0; Feature::COUNT]);
        for record in &self.records {
            for (o, row) in out.iter_mut().zip(record) {
                o.iter_mut().zip(row).for_each(|(o, v)| *o += v / n);
            }
        }
    }

    /// The reward `mean_K P_agent / mean_K P_base − 1` over the stored farm-power pairs; 0 when the
    /// baseline produced nothing (below cut-in), where the ratio is undefined.
    pub fn reward(&self) -> f64 {
        let (agent, base) = self
            .farm_powers_w
            .iter()
            .fold((0.0, 0.0), |(a, b), &(pa, pb)| (a + pa, b + pb));
        if base > 0.0 {
            agent / base - 1.0
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averages_over_the_last_window_only() {
        let mut h = History::new(3, 2);
        for k in 0..5 {
            let v = k as f64;
            h.push(&[[v; Feature::COUNT]], (10.0 + v, 10.0));
        }
        let mut avg = [[0.0; Feature::COUNT]];
        h.average_into(&mut avg);
        assert_eq!(avg[0][0], 3.0);
        assert_eq!(h.now()[0][2], 4.0);
        assert!((h.reward() - (27.0 / 20.0 - 1.0)).abs() < 1e-15);
    }

    #[test]
    fn substep_means_reset_after_take() {
        let mut a = SubstepAverager::new(2);
        a.add([[1.0; 5], [2.0; 5]].into_iter(), 4.0, 2.0);
        a.add([[3.0; 5], [6.0; 5]].into_iter(), 6.0, 4.0);
        let mut rows = [[0.0; 5]; 2];
        assert_eq!(a.take(&mut rows), (5.0, 3.0));
        assert_eq!(rows, [[2.0; 5], [4.0; 5]]);
        a.add([[1.0; 5], [1.0; 5]].into_iter(), 1.0, 1.0);
        assert_eq!(a.take(&mut rows), (1.0, 1.0));
    }
}
