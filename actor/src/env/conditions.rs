//! Episode conditions: training sampling and the evaluation grid (docs/environment.md,
//! "Training sampling", "Evaluation grid").
//!
//! Training episodes draw `U ~ U(8, 15)` m/s, `wd ~ U(255°, 285°)`, `TI = 0.05`, one box uniformly
//! from the training library and each initial yaw `γ_i ~ U(−15°, 15°)` (ranges from
//! [`SamplingConfig`]). The draw is a pure function of `(run_seed, episode_id)`.
//!
//! The evaluation grid is every `(box, U, wd)` of the evaluation library × [`EvaluationConfig`]
//! (6 × 4 × 7 = 168 cases for the paper), enumerated box-major then speed then direction, so a case's
//! `index` is stable for a given config. Evaluation episodes start at zero yaw and last
//! `evaluation_duration_s` (3600 s).

use common::env_config::{EnvConfig, EvaluationConfig, SamplingConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Which turbulence box drives an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoxRef {
    /// No box: uniform, steady inflow.
    Uniform,
    /// Box `i` of the training library.
    Training(usize),
    /// Box `i` of the evaluation library.
    Evaluation(usize),
}

/// A box reference that is not `uniform`, `train:I` or `eval:I`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("box `{text}`: {reason}")]
pub struct BadBoxRef {
    /// The text given.
    pub text: String,
    /// What is wrong with it.
    pub reason: String,
}

impl std::str::FromStr for BoxRef {
    type Err = BadBoxRef;

    /// Parses `uniform`, `train:I` or `eval:I`.
    fn from_str(text: &str) -> Result<Self, BadBoxRef> {
        let bad = |reason: String| BadBoxRef {
            text: text.to_string(),
            reason,
        };
        let index = |s: &str| {
            s.parse::<usize>()
                .map_err(|_| bad(format!("`{s}` is not a box index")))
        };
        match text.split_once(':') {
            None if text == "uniform" => Ok(BoxRef::Uniform),
            Some(("train", i)) => index(i).map(BoxRef::Training),
            Some(("eval", i)) => index(i).map(BoxRef::Evaluation),
            _ => Err(bad("expected uniform, train:I or eval:I".into())),
        }
    }
}

impl std::fmt::Display for BoxRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BoxRef::Uniform => write!(f, "uniform"),
            BoxRef::Training(i) => write!(f, "train:{i}"),
            BoxRef::Evaluation(i) => write!(f, "eval:{i}"),
        }
    }
}

/// How long an episode runs after the reset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EpisodeLength {
    /// `T = passes · X_farm / U` (training episodes; 20 passes in the paper).
    FlowPasses(f64),
    /// A fixed simulated duration, s (evaluation episodes; 3600 s).
    Seconds(f64),
}

/// Everything that defines one episode's physics.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditions {
    /// Free-stream wind speed, m/s.
    pub ws_ms: f64,
    /// Mean wind direction (meteorological), degrees.
    pub wd_deg: f64,
    /// Ambient turbulence intensity.
    pub ti: f64,
    /// The turbulence box.
    pub box_ref: BoxRef,
    /// Initial yaw of every turbine (both farms), degrees.
    pub initial_yaw_deg: Vec<f64>,
    /// Episode length.
    pub length: EpisodeLength,
}

/// A 64-bit mix of the run seed and an episode id (SplitMix64 finaliser), used to seed per-episode
/// generators so that episodes are independent and reproducible.
pub fn episode_seed(run_seed: u64, episode_id: u64) -> u64 {
    common::seeds::mix64(run_seed ^ episode_id.wrapping_mul(common::seeds::GOLDEN_GAMMA))
}

/// Draws the conditions of training episode `episode_id` of the run seeded `run_seed`.
pub fn sample_training(config: &EnvConfig, run_seed: u64, episode_id: u64) -> Conditions {
    sample_with_yaws(
        config,
        run_seed,
        episode_id,
        config.sampling.initial_yaw_range_deg,
    )
}

/// The conditions of demonstration episode `episode_id`: those of [`sample_training`], but the
/// initial yaws drawn from `initial_yaw_range_deg` when it is set (the same wind, direction and
/// box; each yaw at the same place of its range).
pub fn sample_demonstration(
    config: &EnvConfig,
    run_seed: u64,
    episode_id: u64,
    initial_yaw_range_deg: Option<[f64; 2]>,
) -> Conditions {
    let range = initial_yaw_range_deg.unwrap_or(config.sampling.initial_yaw_range_deg);
    sample_with_yaws(config, run_seed, episode_id, range)
}

fn sample_with_yaws(
    config: &EnvConfig,
    run_seed: u64,
    episode_id: u64,
    [yaw_lo, yaw_hi]: [f64; 2],
) -> Conditions {
    let SamplingConfig {
        ws_range_ms: [ws_lo, ws_hi],
        wd_range_deg: [wd_lo, wd_hi],
        ti,
        ..
    } = config.sampling;
    let mut rng = ChaCha8Rng::seed_from_u64(episode_seed(run_seed, episode_id));
    let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * rng.gen::<f64>();
    let ws_ms = uniform(ws_lo, ws_hi);
    let wd_deg = uniform(wd_lo, wd_hi);
    let initial_yaw_deg = (0..config.n_turbines())
        .map(|_| uniform(yaw_lo, yaw_hi))
        .collect();
    let box_ref = BoxRef::Training(rng.gen_range(0..config.boxes.training));
    Conditions {
        ws_ms,
        wd_deg,
        ti,
        box_ref,
        initial_yaw_deg,
        length: EpisodeLength::FlowPasses(config.timing.episode_flow_passes),
    }
}

/// One case of the evaluation grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalCase {
    /// Position in [`evaluation_grid`], stable for a given config.
    pub index: usize,
    /// Free-stream wind speed, m/s.
    pub ws_ms: f64,
    /// Mean wind direction, degrees.
    pub wd_deg: f64,
    /// Index into the evaluation box library.
    pub box_index: usize,
}

impl EvalCase {
    /// The episode conditions of this case: zero initial yaws, the evaluation duration.
    pub fn conditions(&self, config: &EnvConfig) -> Conditions {
        Conditions {
            ws_ms: self.ws_ms,
            wd_deg: self.wd_deg,
            ti: config.evaluation.ti,
            box_ref: BoxRef::Evaluation(self.box_index),
            initial_yaw_deg: vec![0.0; config.n_turbines()],
            length: EpisodeLength::Seconds(config.timing.evaluation_duration_s),
        }
    }
}

/// Every evaluation case, box-major, then wind speed, then direction.
pub fn evaluation_grid(config: &EnvConfig) -> Vec<EvalCase> {
    let EvaluationConfig { wd_deg, ws_ms, .. } = &config.evaluation;
    let mut cases = Vec::with_capacity(config.boxes.evaluation * ws_ms.len() * wd_deg.len());
    for box_index in 0..config.boxes.evaluation {
        for &ws in ws_ms {
            for &wd in wd_deg {
                cases.push(EvalCase {
                    index: cases.len(),
                    ws_ms: ws,
                    wd_deg: wd,
                    box_index,
                });
            }
        }
    }
    cases
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_has_168_stable_cases() {
        let config = EnvConfig::default();
        let grid = evaluation_grid(&config);
        assert_eq!(grid.len(), 168);
        assert!(grid.iter().enumerate().all(|(i, c)| c.index == i));
        assert_eq!(
            (grid[0].ws_ms, grid[0].wd_deg, grid[0].box_index),
            (8.0, 255.0, 0)
        );
        assert_eq!((grid[8].ws_ms, grid[8].wd_deg), (10.0, 260.0));
        assert_eq!(grid[167].box_index, 5);
        let c = grid[30].conditions(&config);
        assert_eq!(c.length, EpisodeLength::Seconds(3600.0));
        assert_eq!(c.box_ref, BoxRef::Evaluation(1));
    }

    #[test]
    fn wide_demonstration_yaws_keep_the_wind_and_box_of_the_episode() {
        let config = EnvConfig::default();
        let mut wider = 0;
        for id in 0..50 {
            let narrow = sample_training(&config, 7, id);
            assert_eq!(sample_demonstration(&config, 7, id, None), narrow);
            let wide = sample_demonstration(&config, 7, id, Some([-45.0, 45.0]));
            assert_eq!(
                (wide.ws_ms, wide.wd_deg, wide.box_ref),
                (narrow.ws_ms, narrow.wd_deg, narrow.box_ref)
            );
            for (w, n) in wide.initial_yaw_deg.iter().zip(&narrow.initial_yaw_deg) {
                // The same place of the range: three times as far from zero.
                assert!((w - 3.0 * n).abs() < 1e-9, "{w} vs {n}");
                wider += usize::from(w.abs() > 15.0);
            }
        }
        assert!(
            wider > 50,
            "about two thirds of 200 yaws lie beyond ±15°: {wider}"
        );
    }

    #[test]
    fn training_draws_are_in_range_and_reproducible() {
        let config = EnvConfig::default();
        for id in 0..200 {
            let c = sample_training(&config, 7, id);
            assert!((8.0..15.0).contains(&c.ws_ms) && (255.0..285.0).contains(&c.wd_deg));
            assert!(c.initial_yaw_deg.iter().all(|y| (-15.0..15.0).contains(y)));
            assert!(matches!(c.box_ref, BoxRef::Training(i) if i < 10));
            assert_eq!(c, sample_training(&config, 7, id));
        }
        assert_ne!(
            sample_training(&config, 7, 0),
            sample_training(&config, 8, 0)
        );
        assert_ne!(
            sample_training(&config, 7, 0),
            sample_training(&config, 7, 1)
        );
    }

    #[test]
    fn box_refs_parse_and_print() {
        for text in ["uniform", "train:3", "eval:0"] {
            assert_eq!(text.parse::<BoxRef>().unwrap().to_string(), text);
        }
        assert!("eval:x"
            .parse::<BoxRef>()
            .unwrap_err()
            .to_string()
            .contains("not a box index"));
        assert!("box:1".parse::<BoxRef>().is_err());
    }
}
