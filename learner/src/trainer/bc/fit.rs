//! The fit both BC phases run (paper Algorithm 1): epochs of shuffled mini-batches with Adam on a
//! network's flat parameters, the validation loss after each, early stopping once it has not
//! improved for `patience` epochs, and the best epoch's parameters restored.

use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Tensor};

use super::error::BcError;
use super::LossCurve;
use crate::trainer::sac::adam::Adam;
use crate::trainer::sac::networks::{PolicyNetwork, TwinCritic};
use crate::trainer::sac::params::FlatParams;

/// A network BC trains: what gives [`fit`] its flat parameters.
pub(crate) trait Fitted {
    /// The network's parameter store.
    fn params_mut(&mut self) -> &mut FlatParams;
}

impl Fitted for PolicyNetwork {
    fn params_mut(&mut self) -> &mut FlatParams {
        &mut self.params
    }
}

impl Fitted for TwinCritic {
    fn params_mut(&mut self) -> &mut FlatParams {
        &mut self.params
    }
}

/// How a phase trains: its name in the logs, Adam's learning rate, the mini-batch size and the
/// early stopping.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FitSettings {
    pub phase: &'static str,
    pub learning_rate: f64,
    pub batch_size: usize,
    pub max_epochs: usize,
    pub patience: usize,
}

/// The demonstration steps flattened, with a random training/validation split of row indices.
#[derive(Debug)]
pub(crate) struct Split {
    pub train: Vec<i64>,
    pub validation: Vec<i64>,
}

impl Split {
    /// Shuffles `0..n` and keeps `validation_fraction` of it (at least one row) for validation.
    pub fn new(n: usize, validation_fraction: f64, rng: &mut ChaCha8Rng) -> Result<Self, BcError> {
        if n < 2 {
            return Err(BcError::TooFewSteps(n));
        }
        let mut rows: Vec<i64> = (0..n as i64).collect();
        rows.shuffle(rng);
        let n_val = ((n as f64 * validation_fraction).round() as usize).clamp(1, n - 1);
        let train = rows.split_off(n_val);
        Ok(Self {
            train,
            validation: rows,
        })
    }

    /// Mini-batches of training rows for one epoch, freshly shuffled.
    pub fn minibatches(
        &mut self,
        batch_size: usize,
        rng: &mut ChaCha8Rng,
        device: Device,
    ) -> Vec<Tensor> {
        self.train.shuffle(rng);
        self.train
            .chunks(batch_size.max(1))
            .map(|c| Tensor::from_slice(c).to_device(device))
            .collect()
    }
}

/// Trains `network` to minimise `loss` over the
/// training rows of `split` until the validation loss stops improving, `max_epochs` pass, or
/// `keep_going` answers false before an epoch; the best epoch's parameters are then restored.
/// `loss(network, rows)` is the mean loss over the rows (an index tensor).
#[allow(clippy::too_many_arguments)]
pub(crate) fn fit<N: Fitted>(
    network: &mut N,
    loss: impl Fn(&N, &Tensor) -> Tensor,
    split: &mut Split,
    rng: &mut ChaCha8Rng,
    device: Device,
    settings: &FitSettings,
    keep_going: &dyn Fn() -> bool,
) -> LossCurve {
    let phase = settings.phase;
    let mut adam = Adam::new(
        &network.params_mut().flat,
        settings.learning_rate,
        (0.9, 0.999),
        1e-8,
    );
    let validation_rows = Tensor::from_slice(&split.validation).to_device(device);
    let mut curve = LossCurve::default();
    let mut best = (f64::INFINITY, network.params_mut().flat.detach().copy());
    let mut patience_used = 0;
    for epoch in 1..=settings.max_epochs {
        if !keep_going() {
            tracing::info!(phase, epoch, "pretraining cut short");
            break;
        }
        let batches = split.minibatches(settings.batch_size, rng, device);
        let mut total = 0.0;
        for rows in &batches {
            let batch_loss = loss(network, rows);
            total += batch_loss.double_value(&[]);
            adam.minimise(&batch_loss, &mut network.params_mut().flat);
        }
        let train = total / batches.len() as f64;
        let validation = tch::no_grad(|| loss(network, &validation_rows).double_value(&[]));
        curve.train.push(train);
        curve.validation.push(validation);
        if validation < best.0 {
            best = (validation, network.params_mut().flat.detach().copy());
            curve.best_epoch = epoch;
            patience_used = 0;
        } else {
            patience_used += 1;
        }
        if epoch % 10 == 0 || epoch == 1 {
            tracing::info!(phase, epoch, train, validation, "pretraining");
        }
        if patience_used >= settings.patience {
            tracing::info!(
                phase,
                epoch,
                best_epoch = curve.best_epoch,
                "early stopping"
            );
            break;
        }
    }
    if curve.best_epoch > 0 {
        tch::no_grad(|| network.params_mut().flat.copy_(&best.1));
    }
    curve
}
