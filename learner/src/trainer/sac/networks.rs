//! The SAC networks: a tanh-squashed Gaussian policy and twin Q critics, all MLPs with ReLU (paper
//! §2.2). The policy network is what SAC calls the actor; here "actor" is only the process that
//! simulates.
//!
//! Each network keeps its parameters in **one flat leaf tensor** ([`FlatParams`]); layers are views into
//! it. One gradient call yields one flat gradient, so an Adam step or a Polyak step is a handful of
//! tensor operations per network instead of a handful per layer.
//!
//! * Policy `π_ψ`: `h = relu(… relu(W_0 s + b_0) …)`, mean `μ = W_μ h + b_μ`,
//!   `log σ = clamp(W_σ h + b_σ, log σ_min, log σ_max)`; the action is `a = tanh(u)`, `u = μ + σ ε`.
//!   Its log-density (change of variables through tanh) is
//!   `log π(a|s) = Σ_d [log N(u_d; μ_d, σ_d) − log(1 − tanh² u_d)]`, with the exact, stable identity
//!   `log(1 − tanh² u) = 2 (log 2 − u − softplus(−2u))`.
//! * Twin critic `Q_φ1, Q_φ2`: both critics are evaluated as one batched network (`bmm` over a leading
//!   axis of size 2), the input being `[s, a]`; the output has shape `[2, B]`.
//!
//! Initialisation follows PyTorch's `nn.Linear` default: weights and biases uniform in `±1/√fan_in`,
//! drawn from a seeded ChaCha stream so that a seed fixes the networks on any device.

use common::policy::NamedTensor;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Tensor};

/// Named tensors laid out in one flat f32 leaf tensor that requires gradients.
#[derive(Debug)]
pub struct FlatParams {
    /// All parameters, concatenated.
    pub flat: Tensor,
    layout: Vec<(String, Vec<i64>, i64)>,
}

impl FlatParams {
    /// Initialises the named shapes uniformly in `±bound` (one bound per tensor) from `rng`.
    fn init(shapes: Vec<(String, Vec<i64>, f64)>, rng: &mut ChaCha8Rng, device: Device) -> Self {
        let mut values = Vec::new();
        let mut layout = Vec::new();
        for (name, shape, bound) in shapes {
            let numel: i64 = shape.iter().product();
            layout.push((name, shape, values.len() as i64));
            values.extend((0..numel).map(|_| rng.gen_range(-bound..bound) as f32));
        }
        let flat = Tensor::from_slice(&values)
            .to_device(device)
            .set_requires_grad(true);
        Self { flat, layout }
    }

    /// The tensor called `name`, as a view of the flat parameters.
    pub fn get(&self, name: &str) -> Tensor {
        let (_, shape, offset) = self
            .layout
            .iter()
            .find(|(n, _, _)| n == name)
            .unwrap_or_else(|| panic!("no parameter {name}"));
        self.flat
            .narrow(0, *offset, shape.iter().product())
            .view(shape.as_slice())
    }

    /// All tensors in layout order, as views from a single split: its backward writes each slice's
    /// gradient into one flat gradient, where one `narrow` per tensor would sum full-size zero-padded
    /// gradients (measured ~15 % of a critic backward pass).
    pub fn views(&self) -> Vec<Tensor> {
        let sizes: Vec<i64> = self
            .layout
            .iter()
            .map(|(_, shape, _)| shape.iter().product())
            .collect();
        let parts = self.flat.split_with_sizes(sizes.as_slice(), 0);
        parts
            .iter()
            .zip(&self.layout)
            .map(|(part, (_, shape, _))| part.view(shape.as_slice()))
            .collect()
    }

    /// All tensors with their names, as views (for checkpoints and export).
    pub fn named(&self) -> Vec<(String, Tensor)> {
        self.layout
            .iter()
            .map(|(name, _, _)| (name.clone(), self.get(name)))
            .collect()
    }

    /// A parameter-free deep copy (for target networks and best-epoch snapshots).
    pub fn detached_copy(&self) -> Self {
        Self {
            flat: self.flat.detach().copy(),
            layout: self.layout.clone(),
        }
    }

    /// Overwrites the values in place with those of `src` (same layout), outside autograd.
    pub fn copy_from(&mut self, src: &Tensor) {
        tch::no_grad(|| self.flat.copy_(src));
    }
}

/// The squashed-Gaussian policy network.
#[derive(Debug)]
pub struct PolicyNetwork {
    /// Parameters: `hidden.{k}.weight/bias`, `mean.weight/bias`, `log_std.weight/bias` (`[out, in]`).
    pub params: FlatParams,
    layers: usize,
    log_std_min: f64,
    log_std_max: f64,
}

/// A sampled action with its log-density.
#[derive(Debug)]
pub struct ActionSample {
    /// `a = tanh(μ + σ ε)`, shape `[B, act_dim]`.
    pub action: Tensor,
    /// `log π(a|s)`, shape `[B]`.
    pub log_prob: Tensor,
}

impl PolicyNetwork {
    /// A freshly initialised policy network for `obs_dim → hidden… → act_dim`.
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        log_std: (f64, f64),
        rng: &mut ChaCha8Rng,
        device: Device,
    ) -> Self {
        let mut shapes = Vec::new();
        let mut fan_in = obs_dim;
        for (k, &width) in hidden.iter().enumerate() {
            shapes.extend(linear_shapes(&format!("hidden.{k}"), fan_in, width));
            fan_in = width;
        }
        shapes.extend(linear_shapes("mean", fan_in, act_dim));
        shapes.extend(linear_shapes("log_std", fan_in, act_dim));
        let params = FlatParams::init(shapes, rng, device);
        Self {
            params,
            layers: hidden.len(),
            log_std_min: log_std.0,
            log_std_max: log_std.1,
        }
    }

    /// `(μ(s), log σ(s))`, each `[B, act_dim]`.
    pub fn forward(&self, obs: &Tensor) -> (Tensor, Tensor) {
        // Layout order: hidden.{k}.weight/bias for each k, then mean, then log_std.
        let p = self.params.views();
        let affine = |x: &Tensor, layer: usize| p[2 * layer + 1].addmm(x, &p[2 * layer].tr());
        let mut h = obs.shallow_clone();
        for k in 0..self.layers {
            h = affine(&h, k).relu();
        }
        let log_std = affine(&h, self.layers + 1).clamp(self.log_std_min, self.log_std_max);
        (affine(&h, self.layers), log_std)
    }

    /// Reparameterised sample `a = tanh(μ + σ ε)` with the given standard-normal noise `ε`.
    pub fn sample(&self, obs: &Tensor, noise: &Tensor) -> ActionSample {
        let (mean, log_std) = self.forward(obs);
        let u = &mean + log_std.exp() * noise;
        let gaussian = (noise.square() * -0.5 - &log_std - 0.5 * (2.0 * std::f64::consts::PI).ln())
            .sum_dim_intlist(-1, false, None);
        let log_prob = gaussian - log_one_minus_tanh_sq(&u).sum_dim_intlist(-1, false, None);
        ActionSample {
            action: u.tanh(),
            log_prob,
        }
    }

    /// `log π(a|s)` of given actions, `[B]`, from their pre-squash values `â = atanh(a)` and the
    /// change-of-variables term `Σ_d log(1 − a_d²)` ([`ExpertActions`] computes both once).
    pub fn log_density(&self, obs: &Tensor, pre_squash: &Tensor, log_det: &Tensor) -> Tensor {
        let (mean, log_std) = self.forward(obs);
        let z = (pre_squash - mean) / log_std.exp();
        let gaussian = (z.square() * -0.5 - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln())
            .sum_dim_intlist(-1, false, None);
        gaussian - log_det
    }

    /// The network in `common`'s policy weight format (what actors load for inference).
    pub fn export(&self) -> Vec<NamedTensor> {
        let mut out: Vec<NamedTensor> = self
            .params
            .named()
            .iter()
            .map(|(name, t)| to_named(name, t))
            .collect();
        let bounds = vec![self.log_std_min as f32, self.log_std_max as f32];
        out.push(NamedTensor {
            name: "log_std_bounds".into(),
            shape: vec![2],
            data: bounds,
        });
        out
    }
}

/// Given actions in `[-1, 1]` (an expert's), ready for [`PolicyNetwork::log_density`]: clipped into
/// `[−1 + ε, 1 − ε]`, inverted through the squashing and with their log-determinant term.
#[derive(Debug)]
pub struct ExpertActions {
    /// `â = atanh(clip(a))`, `[B, act_dim]`.
    pub pre_squash: Tensor,
    /// `Σ_d log(1 − clip(a)_d²)`, `[B]` (`tanh² â = a²`, so no `tanh` is needed).
    pub log_det: Tensor,
}

impl ExpertActions {
    /// Prepares `actions` (`[B, act_dim]`), clipping them `clip_eps` inside the bounds.
    pub fn new(actions: &Tensor, clip_eps: f64) -> Self {
        let clipped = actions.clamp(-1.0 + clip_eps, 1.0 - clip_eps);
        let log_det = (-clipped.square() + 1.0)
            .log()
            .sum_dim_intlist(-1, false, None);
        Self {
            pre_squash: clipped.atanh(),
            log_det,
        }
    }

    /// The rows `rows` (an index tensor) of both parts.
    pub fn select(&self, rows: &Tensor) -> Self {
        Self {
            pre_squash: self.pre_squash.index_select(0, rows),
            log_det: self.log_det.index_select(0, rows),
        }
    }
}

/// `log(1 − tanh² u)` computed as `2 (log 2 − u − softplus(−2u))`, exact and free of cancellation.
pub fn log_one_minus_tanh_sq(u: &Tensor) -> Tensor {
    ((u * -2.0).softplus() + u - std::f64::consts::LN_2) * -2.0
}

/// The twin critics `Q_φ1, Q_φ2` as one batched MLP.
#[derive(Debug)]
pub struct TwinCritic {
    /// Parameters: `layer.{k}.weight` `[2, in, out]` and `layer.{k}.bias` `[2, 1, out]`; the last layer
    /// has `out = 1`.
    pub params: FlatParams,
    layers: usize,
}

impl TwinCritic {
    /// Freshly initialised twin critics on `[s, a]` of width `obs_dim + act_dim`.
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        rng: &mut ChaCha8Rng,
        device: Device,
    ) -> Self {
        let mut shapes = Vec::new();
        let mut fan_in = obs_dim + act_dim;
        for (k, &width) in hidden.iter().chain(std::iter::once(&1)).enumerate() {
            let bound = 1.0 / (fan_in as f64).sqrt();
            shapes.push((
                format!("layer.{k}.weight"),
                vec![2, fan_in as i64, width as i64],
                bound,
            ));
            shapes.push((format!("layer.{k}.bias"), vec![2, 1, width as i64], bound));
            fan_in = width;
        }
        Self {
            params: FlatParams::init(shapes, rng, device),
            layers: hidden.len() + 1,
        }
    }

    /// A copy with the same values, for the target critics.
    pub fn target_copy(&self) -> Self {
        Self {
            params: self.params.detached_copy(),
            layers: self.layers,
        }
    }

    /// `Q_k(s, a)` for k = 1, 2, shape `[2, B]`.
    pub fn forward(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        let x = Tensor::cat(&[obs, action], 1);
        let batch = x.size()[0];
        let mut h = x.unsqueeze(0).expand([2, batch, x.size()[1]], false);
        let p = self.params.views();
        for k in 0..self.layers {
            h = p[2 * k + 1].baddbmm(&h, &p[2 * k], 1.0, 1.0);
            if k + 1 < self.layers {
                h = h.relu();
            }
        }
        h.squeeze_dim(-1)
    }

    /// Folds an affine output map `Q ← σ Q + μ` into the last layer (`W ← σ W`, `b ← σ b + μ`).
    pub fn fold_output_affine(&mut self, scale: f64, shift: f64) {
        let last = self.layers - 1;
        tch::no_grad(|| {
            let mut w = self.params.get(&format!("layer.{last}.weight"));
            let mut b = self.params.get(&format!("layer.{last}.bias"));
            let _ = w.g_mul_scalar_(scale);
            let _ = b.g_mul_scalar_(scale).g_add_scalar_(shift);
        });
    }
}

fn linear_shapes(name: &str, fan_in: usize, fan_out: usize) -> [(String, Vec<i64>, f64); 2] {
    let bound = 1.0 / (fan_in as f64).sqrt();
    [
        (
            format!("{name}.weight"),
            vec![fan_out as i64, fan_in as i64],
            bound,
        ),
        (format!("{name}.bias"), vec![fan_out as i64], bound),
    ]
}

/// Copies a tensor to the CPU as a [`NamedTensor`].
pub fn to_named(name: &str, t: &Tensor) -> NamedTensor {
    let t = t
        .detach()
        .to_device(Device::Cpu)
        .to_kind(Kind::Float)
        .contiguous();
    let shape = t.size().iter().map(|&d| d as usize).collect();
    let data = Vec::<f32>::try_from(&t.view([-1])).expect("a float tensor converts to Vec<f32>");
    NamedTensor {
        name: name.to_string(),
        shape,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn log_density_matches_the_naive_formula_and_critics_fold() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let policy = PolicyNetwork::new(5, 3, &[16, 16], (-20.0, 2.0), &mut rng, Device::Cpu);
        let obs = Tensor::randn([7, 5], (Kind::Float, Device::Cpu));
        let noise = Tensor::randn([7, 3], (Kind::Float, Device::Cpu));
        let s = policy.sample(&obs, &noise);
        let (mean, log_std) = policy.forward(&obs);
        let u = &mean + log_std.exp() * &noise;
        let naive = (-((&u - &mean) / log_std.exp()).square() * 0.5
            - &log_std
            - 0.5 * (2.0 * std::f64::consts::PI).ln()
            - (-u.tanh().square() + 1.0 + 1e-12).log())
        .sum_dim_intlist(-1, false, None);
        assert!(s.log_prob.allclose(&naive, 1e-4, 1e-4, false));
        assert!(s.action.abs().max().double_value(&[]) <= 1.0);

        let mut critic = TwinCritic::new(5, 3, &[16, 16], &mut rng, Device::Cpu);
        let act = s.action.detach();
        let before = critic.forward(&obs, &act);
        assert_eq!(before.size(), [2, 7]);
        critic.fold_output_affine(3.0, -2.0);
        let after = critic.forward(&obs, &act);
        assert!(after.allclose(&(before * 3.0 - 2.0), 1e-5, 1e-5, false));
    }
}
