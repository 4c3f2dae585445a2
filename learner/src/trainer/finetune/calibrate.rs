//! What happens once, between behaviour cloning and online training: α and its target entropy
//! taken from the pretrained policy, and critic updates towards SAC's own soft Bellman targets on
//! the demonstrations.

use super::config::{AlphaStart, Finetune, TargetEntropy};
use super::demo_rows::{DemoRows, DrawPurpose};
use crate::trainer::sac::Sac;

/// What the calibration changed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Calibration {
    /// The α set (`None`: left at `sac.initial_alpha`).
    pub alpha: Option<f64>,
    /// The target entropy set (`None`: left as configured).
    pub target_entropy: Option<f64>,
    /// Critic loss of the first and the last soft Bellman update on the demonstrations.
    pub critic_td_loss: Option<(f64, f64)>,
}

/// Mean of `|x|` over `values` (0 for none).
fn mean_abs(values: &[f32]) -> f64 {
    values.iter().map(|v| f64::from(v.abs())).sum::<f64>() / values.len().max(1) as f64
}

/// Sets the target entropy to `f.target_entropy_scale` × the configured one when the scale is not
/// 1 (with or without demonstrations); returns the target set.
pub fn scale_target_entropy(sac: &mut Sac, f: &Finetune) -> Option<f64> {
    if f.target_entropy_scale == 1.0 {
        return None;
    }
    let target = f.target_entropy_scale * sac.target_entropy();
    sac.set_target_entropy(Some(target));
    Some(target)
}

/// Applies the pretraining-time options of `f` to the pretrained agent: first α and the target
/// entropy (measured on every demonstration state), then `f.critic_td_updates` critic-only updates
/// on demonstration batches of `batch_size`.
pub fn calibrate(sac: &mut Sac, demos: &DemoRows, f: &Finetune, batch_size: usize) -> Calibration {
    let mut done = Calibration::default();
    if f.alpha_start == AlphaStart::Matched || f.target_entropy == TargetEntropy::Pretrained {
        let log_probs = sac.sampled_log_probs(&demos.all().obs);
        let mean_log_prob =
            log_probs.iter().map(|&v| f64::from(v)).sum::<f64>() / log_probs.len() as f64;
        if f.target_entropy == TargetEntropy::Pretrained {
            sac.set_target_entropy(Some(-mean_log_prob));
            done.target_entropy = Some(-mean_log_prob);
        }
        let reward_scale = mean_abs(&demos.all().rewards);
        if f.alpha_start == AlphaStart::Matched && reward_scale > 0.0 {
            // The entropy term of a step is α·|log π|; the reward of a step is about mean|r|.
            let alpha = f.alpha_entropy_share * reward_scale / mean_abs(&log_probs).max(1e-3);
            sac.set_alpha(alpha);
            done.alpha = Some(alpha);
        }
    }
    for k in 0..f.critic_td_updates {
        let batch = demos.sample(batch_size, DrawPurpose::CriticPretraining, k);
        let loss = sac.critic_td_update(&batch);
        let first = done.critic_td_loss.map_or(loss, |(first, _)| first);
        done.critic_td_loss = Some((first, loss));
    }
    done
}
