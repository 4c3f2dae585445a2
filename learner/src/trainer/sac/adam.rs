//! Adam on one flat parameter tensor, with its state exposed for checkpoints.
//!
//! `m ← β1 m + (1 − β1) g`, `v ← β2 v + (1 − β2) g²`,
//! `p ← p − lr/(1 − β1ᵗ) · m / (√v / √(1 − β2ᵗ) + ε)` — PyTorch's formulation. tch's optimiser keeps its
//! state inside libtorch where a checkpoint cannot reach it; this one is a few tensor operations on the
//! flat parameters of [`super::params::FlatParams`], which also makes it a fused step.

use tch::Tensor;

/// Adam state for one flat parameter tensor.
#[derive(Debug)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    /// First-moment estimate `m`.
    pub m: Tensor,
    /// Second-moment estimate `v`.
    pub v: Tensor,
    /// Steps taken, `t`.
    pub steps: u64,
}

impl Adam {
    /// Zero state for parameters shaped like `params`.
    pub fn new(params: &Tensor, lr: f64, betas: (f64, f64), eps: f64) -> Self {
        let zeros = || params.detach().zeros_like();
        Self {
            lr,
            beta1: betas.0,
            beta2: betas.1,
            eps,
            m: zeros(),
            v: zeros(),
            steps: 0,
        }
    }

    /// The same hyper-parameters and step count with other moments (one member's part of a
    /// population's, or a stack of members').
    pub fn with_moments(&self, m: Tensor, v: Tensor) -> Self {
        Self { m, v, ..*self }
    }

    /// One step on `params` with gradient `grad`, outside autograd.
    pub fn step(&mut self, params: &mut Tensor, grad: &Tensor) {
        tch::no_grad(|| {
            self.steps += 1;
            let t = self.steps as i32;
            let _ = self.m.lerp_(grad, 1.0 - self.beta1);
            let _ = self.v.lerp_(&grad.square(), 1.0 - self.beta2);
            let correction2 = (1.0 - self.beta2.powi(t)).sqrt();
            let step_size = self.lr / (1.0 - self.beta1.powi(t));
            let denom = (self.v.sqrt() / correction2).g_add_scalar_(self.eps);
            let _ = params.g_sub_(&(&self.m / denom * step_size));
        });
    }

    /// Gradient of `loss` with respect to `params` (nothing accumulates in `.grad`), then one step.
    pub fn minimise(&mut self, loss: &Tensor, params: &mut Tensor) {
        let grad = Tensor::run_backward(&[loss], &[&*params], false, false).remove(0);
        self.step(params, &grad);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind};

    #[test]
    fn first_step_moves_each_parameter_by_lr_against_its_gradient_sign() {
        let mut p = Tensor::from_slice(&[1.0f32, -2.0, 3.0]).set_requires_grad(true);
        let mut adam = Adam::new(&p, 0.1, (0.9, 0.999), 1e-8);
        let loss = (&p * Tensor::from_slice(&[2.0f32, -1.0, 0.5])).sum(Kind::Float);
        adam.minimise(&loss, &mut p);
        let got = Vec::<f32>::try_from(&p.detach()).unwrap();
        for (g, want) in got.iter().zip([0.9f32, -1.9, 2.9]) {
            assert!((g - want).abs() < 1e-6, "{got:?}");
        }
        assert_eq!(adam.steps, 1);
        assert_eq!(adam.m.device(), Device::Cpu);
    }
}
