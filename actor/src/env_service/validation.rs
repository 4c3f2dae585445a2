//! Checks of incoming requests before any environment is touched, so that a refused call changes
//! nothing: repeated environment ids, action lengths, non-finite or out-of-range actions, and reset
//! options (turned into the episode's [`Conditions`] here).

use common::env_config::EnvConfig;

use super::error::EnvServiceError;
use crate::env::conditions::BadBoxRef;
use crate::env::conditions::{evaluation_grid, sample_training};
use crate::env::{BoxRef, Conditions, EpisodeLength};
use common::proto::ResetOptions;

/// Slack allowed on the [-1, 1] action bounds for float rounding in other languages (as the
/// learner allows).
const ACTION_BOUND_SLACK: f32 = 1e-4;

/// Refuses an empty list and any id listed twice (`field` names the list).
pub fn check_unique_ids(ids: &[u64], field: &str) -> Result<(), EnvServiceError> {
    if ids.is_empty() {
        return Err(EnvServiceError::field(field, "lists no environment"));
    }
    for (i, id) in ids.iter().enumerate() {
        if let Some(first) = ids[..i].iter().position(|other| other == id) {
            return Err(EnvServiceError::field(
                format!("{field}[{i}]"),
                format!("environment {id} is listed twice (also at [{first}])"),
            ));
        }
    }
    Ok(())
}

/// Checks a flat `envs × action_dim` action array: its length, and that every value is finite
/// and within [-1, 1]. Whether `action_dim` fits each environment is checked with the environment.
pub fn check_actions(
    actions: &[f32],
    action_dim: usize,
    envs: usize,
) -> Result<(), EnvServiceError> {
    if action_dim == 0 {
        return Err(EnvServiceError::field(
            "action_dim",
            "is 0 (one value per turbine)",
        ));
    }
    if actions.len() != envs * action_dim {
        return Err(EnvServiceError::field(
            "actions",
            format!(
                "has {} values for {envs} environments × action_dim {action_dim} (expected {})",
                actions.len(),
                envs * action_dim
            ),
        ));
    }
    for (i, &a) in actions.iter().enumerate() {
        let place = || {
            format!(
                "actions[{i}] (environment #{}, turbine {})",
                i / action_dim,
                i % action_dim
            )
        };
        if !a.is_finite() {
            return Err(EnvServiceError::field(
                place(),
                format!("is {a} (values must be finite)"),
            ));
        }
        if a.abs() > 1.0 + ACTION_BOUND_SLACK {
            return Err(EnvServiceError::field(
                place(),
                format!("= {a} lies outside [-1, 1]"),
            ));
        }
    }
    Ok(())
}

/// Refuses an environment whose spaces differ from the call's: every environment of one call
/// takes `action_dim` values and gives `observation_dim` values.
pub fn check_spaces(
    config: &EnvConfig,
    env_id: u64,
    action_dim: usize,
    observation_dim: usize,
) -> Result<(), EnvServiceError> {
    if config.action_dim() != action_dim {
        return Err(EnvServiceError::field(
            "action_dim",
            format!(
                "is {action_dim} but environment {env_id} takes {} values per action (one per turbine)",
                config.action_dim()
            ),
        ));
    }
    if config.observation_dim() != observation_dim {
        return Err(EnvServiceError::field(
            "env_ids",
            format!(
                "environment {env_id} gives {} observation values, the first listed {observation_dim}: \
                 one call steps environments of one shape",
                config.observation_dim()
            ),
        ));
    }
    Ok(())
}

/// The conditions of an episode: the training draw of `seed`, then the evaluation case and the
/// single fields of `options` on top. `field` prefixes the names in errors (e.g. `resets[2].options`).
pub fn episode_conditions(
    config: &EnvConfig,
    seed: u64,
    options: Option<&ResetOptions>,
    field: &str,
) -> Result<Conditions, EnvServiceError> {
    let mut conditions = sample_training(config, seed, 0);
    let Some(o) = options else {
        return Ok(conditions);
    };
    let bad =
        |name: &str, reason: String| EnvServiceError::field(format!("{field}.{name}"), reason);
    if let Some(case) = o.evaluation_case {
        let grid = evaluation_grid(config);
        let chosen = grid.get(case as usize).ok_or_else(|| {
            bad(
                "evaluation_case",
                format!("is {case} but the evaluation grid has {} cases", grid.len()),
            )
        })?;
        conditions = chosen.conditions(config);
    }
    if let Some(ws) = o.ws_ms {
        if !(ws.is_finite() && ws > 0.0) {
            return Err(bad(
                "ws_ms",
                format!("is {ws} (must be a positive wind speed)"),
            ));
        }
        conditions.ws_ms = ws;
    }
    if let Some(wd) = o.wd_deg {
        if !wd.is_finite() {
            return Err(bad("wd_deg", format!("is {wd} (must be finite)")));
        }
        conditions.wd_deg = wd;
    }
    if let Some(ti) = o.ti {
        if !(ti.is_finite() && ti >= 0.0) {
            return Err(bad("ti", format!("is {ti} (must be finite and >= 0)")));
        }
        conditions.ti = ti;
    }
    if let Some(text) = &o.r#box {
        conditions.box_ref = parse_box(config, text).map_err(|reason| bad("box", reason))?;
    }
    let n = config.n_turbines();
    match o.initial_yaw_deg.len() {
        0 => {}
        1 => conditions.initial_yaw_deg = vec![o.initial_yaw_deg[0]; n],
        k if k == n => conditions.initial_yaw_deg.clone_from(&o.initial_yaw_deg),
        k => {
            return Err(bad(
                "initial_yaw_deg",
                format!("has {k} values for {n} turbines (give one for all or one per turbine)"),
            ))
        }
    }
    if let Some(i) = conditions
        .initial_yaw_deg
        .iter()
        .position(|y| !y.is_finite())
    {
        return Err(bad(
            &format!("initial_yaw_deg[{i}]"),
            "must be finite".into(),
        ));
    }
    if let Some(duration) = o.duration_s {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(bad(
                "duration_s",
                format!("is {duration} (must be positive)"),
            ));
        }
        conditions.length = EpisodeLength::Seconds(duration);
    }
    Ok(conditions)
}

/// A box reference that exists in `config`'s libraries.
fn parse_box(config: &EnvConfig, text: &str) -> Result<BoxRef, String> {
    let box_ref: BoxRef = text.parse().map_err(|error: BadBoxRef| error.to_string())?;
    let (index, size, name) = match box_ref {
        BoxRef::Uniform => return Ok(box_ref),
        BoxRef::Training(i) => (i, config.boxes.training, "boxes.training"),
        BoxRef::Evaluation(i) => (i, config.boxes.evaluation, "boxes.evaluation"),
    };
    if index >= size {
        return Err(format!("`{text}`: the library has {size} boxes ({name})"));
    }
    Ok(box_ref)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(error: EnvServiceError) -> String {
        error.to_string()
    }

    #[test]
    fn repeated_and_missing_ids_are_refused() {
        check_unique_ids(&[3, 1, 2], "env_ids").unwrap();
        let repeated = message(check_unique_ids(&[3, 1, 3], "env_ids").unwrap_err());
        assert!(
            repeated.contains("env_ids[2]") && repeated.contains("environment 3"),
            "{repeated}"
        );
        assert!(message(check_unique_ids(&[], "env_ids").unwrap_err()).contains("no environment"));
    }

    #[test]
    fn actions_are_checked_for_length_finiteness_and_range() {
        check_actions(&[0.0, 1.0, -1.0, 0.5], 2, 2).unwrap();
        let short = message(check_actions(&[0.0; 3], 2, 2).unwrap_err());
        assert!(short.contains("has 3 values for 2 environments"), "{short}");
        let nan = message(check_actions(&[0.0, 0.0, f32::NAN, 0.0], 2, 2).unwrap_err());
        assert!(
            nan.contains("actions[2] (environment #1, turbine 0)") && nan.contains("NaN"),
            "{nan}"
        );
        let wide = message(check_actions(&[0.0, 1.5], 2, 1).unwrap_err());
        assert!(wide.contains("outside [-1, 1]"), "{wide}");
        assert!(check_actions(&[], 0, 1).is_err());
    }

    #[test]
    fn a_wrong_action_dimension_names_the_environment() {
        let config = EnvConfig::default();
        check_spaces(&config, 7, 4, 24).unwrap();
        let error = message(check_spaces(&config, 7, 3, 24).unwrap_err());
        assert!(
            error.starts_with("action_dim: is 3 but environment 7 takes 4"),
            "{error}"
        );
    }

    #[test]
    fn options_override_the_seeded_draw() {
        let config = EnvConfig::default();
        let drawn = episode_conditions(&config, 9, None, "o").unwrap();
        assert_eq!(drawn, sample_training(&config, 9, 0));
        let options = ResetOptions {
            ws_ms: Some(11.0),
            r#box: Some("eval:2".into()),
            initial_yaw_deg: vec![5.0],
            duration_s: Some(600.0),
            ..ResetOptions::default()
        };
        let fixed = episode_conditions(&config, 9, Some(&options), "o").unwrap();
        assert_eq!((fixed.ws_ms, fixed.wd_deg), (11.0, drawn.wd_deg));
        assert_eq!(fixed.box_ref, BoxRef::Evaluation(2));
        assert_eq!(fixed.initial_yaw_deg, vec![5.0; 4]);
        assert_eq!(fixed.length, EpisodeLength::Seconds(600.0));
    }

    #[test]
    fn an_evaluation_case_sets_the_grid_conditions() {
        let config = EnvConfig::default();
        let options = ResetOptions {
            evaluation_case: Some(8),
            ..ResetOptions::default()
        };
        let case = episode_conditions(&config, 1, Some(&options), "o").unwrap();
        assert_eq!(case, evaluation_grid(&config)[8].conditions(&config));
        let beyond = ResetOptions {
            evaluation_case: Some(168),
            ..ResetOptions::default()
        };
        let error = message(episode_conditions(&config, 1, Some(&beyond), "o").unwrap_err());
        assert!(error.starts_with("o.evaluation_case: is 168"), "{error}");
    }

    #[test]
    fn bad_options_name_their_field() {
        let config = EnvConfig::default();
        let refuse = |options: ResetOptions| {
            message(
                episode_conditions(&config, 1, Some(&options), "resets[0].options").unwrap_err(),
            )
        };
        let ws = refuse(ResetOptions {
            ws_ms: Some(-3.0),
            ..Default::default()
        });
        assert!(ws.starts_with("resets[0].options.ws_ms"), "{ws}");
        let box_text = refuse(ResetOptions {
            r#box: Some("train:10".into()),
            ..Default::default()
        });
        assert!(box_text.contains("the library has 10 boxes"), "{box_text}");
        let yaws = refuse(ResetOptions {
            initial_yaw_deg: vec![0.0, 1.0],
            ..Default::default()
        });
        assert!(yaws.contains("2 values for 4 turbines"), "{yaws}");
        let duration = refuse(ResetOptions {
            duration_s: Some(0.0),
            ..Default::default()
        });
        assert!(duration.contains("duration_s"), "{duration}");
    }
}
