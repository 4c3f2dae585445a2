//! What a farm operator asks of each group's learning curve: where it starts, how deep it dips
//! after that, when it first reaches the LUT's mean, and where it ends; each as the mean ± std over
//! the seeds (every seed's own curve first, then the statistics).

use std::collections::BTreeMap;

use super::data::Group;
use super::stats::mean_std;
use super::summary::GroupCell;

/// A mean over seeds and their sample standard deviation (0 with one seed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverSeeds {
    /// Mean.
    pub mean: f64,
    /// Standard deviation.
    pub std: f64,
    /// How many seeds it is over.
    pub seeds: usize,
}

impl OverSeeds {
    fn of(values: &[f64]) -> Option<Self> {
        mean_std(values).map(|(mean, std)| Self {
            mean,
            std,
            seeds: values.len(),
        })
    }
}

/// The milestones of one group.
#[derive(Debug, Clone, PartialEq)]
pub struct Milestones {
    /// Arm and level.
    pub group: Group,
    /// Seeds with an evaluated curve.
    pub seeds: usize,
    /// Gain at step 0 (if evaluated there).
    pub start: Option<OverSeeds>,
    /// Each seed's lowest gain after step 0.
    pub dip: Option<OverSeeds>,
    /// Each seed's first snapshot step with a gain at or above the LUT's mean, in seed order;
    /// `None` for a seed that never reached it.
    pub lut_steps: Vec<Option<u64>>,
    /// Gain at the last snapshot every seed evaluated.
    pub last: Option<OverSeeds>,
    /// That snapshot's step.
    pub last_step: Option<u64>,
}

impl Milestones {
    /// The mean over seeds of their steps to the LUT, when every seed reached it.
    pub fn lut_step_mean(&self) -> Option<OverSeeds> {
        let steps: Option<Vec<f64>> = self.lut_steps.iter().map(|s| s.map(|s| s as f64)).collect();
        OverSeeds::of(&steps?)
    }
}

/// The milestones of every group of `cells`, in the order of `groups`; `lut_mean` is the LUT's
/// mean gain (no LUT steps without it).
pub fn milestones(groups: &[Group], cells: &[GroupCell], lut_mean: Option<f64>) -> Vec<Milestones> {
    groups
        .iter()
        .map(|group| {
            // seed → (step, gain), ascending steps.
            let mut curves: BTreeMap<u64, Vec<(u64, f64)>> = BTreeMap::new();
            let mut own: Vec<&GroupCell> = cells.iter().filter(|c| c.group == *group).collect();
            own.sort_by_key(|c| c.step);
            for cell in &own {
                for &(seed, gain) in &cell.per_seed {
                    curves.entry(seed).or_default().push((cell.step, gain));
                }
            }
            let gains_at = |step: u64| -> Vec<f64> {
                curves
                    .values()
                    .filter_map(|c| c.iter().find(|p| p.0 == step).map(|p| p.1))
                    .collect()
            };
            let start = OverSeeds::of(&gains_at(0));
            let dips: Vec<f64> = curves
                .values()
                .filter_map(|c| {
                    c.iter()
                        .filter(|p| p.0 > 0)
                        .map(|p| p.1)
                        .min_by(f64::total_cmp)
                })
                .collect();
            let lut_steps = match lut_mean {
                Some(lut) => curves
                    .values()
                    .map(|c| c.iter().find(|p| p.1 >= lut).map(|p| p.0))
                    .collect(),
                None => Vec::new(),
            };
            let last_step = own
                .iter()
                .rev()
                .find(|c| c.per_seed.len() == curves.len())
                .map(|c| c.step);
            Milestones {
                group: group.clone(),
                seeds: curves.len(),
                start,
                dip: OverSeeds::of(&dips),
                lut_steps,
                last: last_step.and_then(|s| OverSeeds::of(&gains_at(s))),
                last_step,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(step: u64, per_seed: &[(u64, f64)]) -> GroupCell {
        let values: Vec<f64> = per_seed.iter().map(|p| p.1).collect();
        let (mean, std) = mean_std(&values).unwrap();
        GroupCell {
            group: Group {
                arm: "safe".into(),
                level: 50,
            },
            step,
            per_seed: per_seed.to_vec(),
            mean,
            std,
        }
    }

    #[test]
    fn dips_lut_steps_and_the_last_snapshot_come_from_each_seeds_curve() {
        let cells = [
            cell(0, &[(1, -4.0), (2, -2.0)]),
            cell(1000, &[(1, -10.0), (2, 1.0)]),
            cell(5000, &[(1, 6.0), (2, -1.0)]),
            cell(10000, &[(1, 7.0), (2, 6.5)]),
            cell(20000, &[(1, 8.0)]),
        ];
        let group = cells[0].group.clone();
        let found = milestones(&[group], &cells, Some(5.8));
        let m = &found[0];
        assert_eq!(m.seeds, 2);
        assert_eq!(m.start.unwrap().mean, -3.0);
        // Seed 1 dips to −10, seed 2 to −1 (step 0 does not count).
        assert_eq!(m.dip.unwrap().mean, -5.5);
        assert_eq!(m.lut_steps, [Some(5000), Some(10000)]);
        assert_eq!(m.lut_step_mean().unwrap().mean, 7500.0);
        assert_eq!(
            m.last_step,
            Some(10000),
            "the last step every seed evaluated"
        );
        assert_eq!(m.last.unwrap().mean, 6.75);
        let without_lut = milestones(&[cells[0].group.clone()], &cells[..2], None);
        assert!(without_lut[0].lut_steps.is_empty());
        assert!(without_lut[0].lut_step_mean().is_none());
    }
}
