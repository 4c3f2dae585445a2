//! The SAC networks: a tanh-squashed Gaussian policy and twin Q critics, all MLPs with ReLU (paper
//! §2.2). The policy network is what SAC calls the actor; here "actor" is only the process that
//! simulates.
//!
//! Each network holds the parameters of **P members** (independent agents of a population; P = 1 for
//! a single run) in **one flat leaf tensor** ([`FlatParams`]); layers are views into it with a
//! leading member axis, so one batched matrix product (`baddbmm`) evaluates every member's layer
//! and one gradient call yields one flat gradient: an Adam step or a Polyak step is a handful of
//! tensor operations for the whole population.
//!
//! * Policy `π_ψ`: `h = relu(… relu(W_0 s + b_0) …)`, mean `μ = W_μ h + b_μ`,
//!   `log σ = clamp(W_σ h + b_σ, log σ_min, log σ_max)`; the action is `a = tanh(u)`, `u = μ + σ ε`.
//!   Its log-density (change of variables through tanh) is
//!   `log π(a|s) = Σ_d [log N(u_d; μ_d, σ_d) − log(1 − tanh² u_d)]`, with the exact, stable identity
//!   `log(1 − tanh² u) = 2 (log 2 − u − softplus(−2u))`. Weights are stored `[P, in, out]`.
//! * Twin critic `Q_φ1, Q_φ2`: the two critics of every member are one batched network over a
//!   leading axis of size 2P (member p owns rows 2p and 2p + 1), the input being `[s, a]`.
//!
//! Inputs are `[P, B, width]`; a 2-D input `[B, width]` is read as the only member of a one-member
//! network and the output then has no member axis either.
//!
//! Initialisation follows PyTorch's `nn.Linear` default: weights and biases uniform in `±1/√fan_in`,
//! drawn from each member's seeded ChaCha stream in the order of a single agent's layers (policy
//! weights drawn `[out, in]` like `nn.Linear`'s), so a member starts exactly where a single agent with
//! its seed starts, on any device.

use common::policy::NamedTensor;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Tensor};

/// One parameter tensor of one member, as [`FlatParams::init`] draws it.
struct ParamSpec {
    name: String,
    /// The member's block, `[k, …]`: `k` = 1 for the policy, 2 for the twin critics.
    block: Vec<i64>,
    /// How its values start.
    init: Init,
    /// Drawn in the order of the block's last two axes swapped (a `[k, in, out]` block drawn as
    /// `nn.Linear`'s `[out, in]` weight).
    drawn_transposed: bool,
}

/// How a parameter tensor starts.
#[derive(Clone, Copy)]
enum Init {
    /// Drawn uniformly in `±bound` from the member's stream.
    Uniform(f64),
    /// Every value this one; nothing is drawn (the other tensors' draws stay as they were).
    Constant(f32),
}

/// Named tensors of P members laid out in one flat f32 leaf tensor that requires gradients. Tensor
/// `name` has shape `[k·P, …]`; member p owns its rows `k·p .. k·p + k`.
#[derive(Debug)]
pub struct FlatParams {
    /// All parameters, concatenated.
    pub flat: Tensor,
    layout: Vec<(String, Vec<i64>, i64)>,
    members: usize,
}

impl FlatParams {
    /// Draws every member's tensors from its own stream (`rngs[p]`, in spec order) and lays them out.
    fn init(specs: Vec<ParamSpec>, rngs: &mut [ChaCha8Rng], device: Device) -> Self {
        let members = rngs.len();
        let drawn: Vec<Vec<Vec<f32>>> = rngs
            .iter_mut()
            .map(|rng| specs.iter().map(|spec| draw(spec, rng)).collect())
            .collect();
        let mut values = Vec::new();
        let mut layout = Vec::new();
        for (t, spec) in specs.iter().enumerate() {
            let mut shape = spec.block.clone();
            shape[0] *= members as i64;
            layout.push((spec.name.clone(), shape, values.len() as i64));
            for member in &drawn {
                values.extend_from_slice(&member[t]);
            }
        }
        let flat = Tensor::from_slice(&values)
            .to_device(device)
            .set_requires_grad(true);
        Self {
            flat,
            layout,
            members,
        }
    }

    /// The tensor called `name` (all members), as a view of the flat parameters.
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

    /// Member `member`'s block of the tensor called `name`, `[k, …]`, as a view.
    pub fn member(&self, name: &str, member: usize) -> Tensor {
        let all = self.get(name);
        let k = all.size()[0] / self.members as i64;
        all.narrow(0, k * member as i64, k)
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

    /// All tensors with their names, as views (for checkpoints).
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
            members: self.members,
        }
    }

    /// Overwrites the values in place with those of `src` (same layout), outside autograd.
    pub fn copy_from(&mut self, src: &Tensor) {
        tch::no_grad(|| self.flat.copy_(src));
    }

    /// Member `member`'s part of `flat`, a tensor laid out like these parameters (the parameters
    /// themselves or an Adam moment), as a one-member flat tensor (a copy).
    pub fn member_part(&self, flat: &Tensor, member: usize) -> Tensor {
        let parts: Vec<Tensor> = self
            .layout
            .iter()
            .map(|(_, shape, offset)| {
                let block = shape.iter().product::<i64>() / self.members as i64;
                flat.narrow(0, offset + block * member as i64, block)
            })
            .collect();
        tch::no_grad(|| Tensor::cat(&parts, 0))
    }

    /// The layout of the same tensors for `members` members.
    fn layout_for(&self, members: usize) -> Vec<(String, Vec<i64>, i64)> {
        let mut layout = Vec::new();
        let mut offset = 0;
        for (name, shape, _) in &self.layout {
            let mut resized = shape.clone();
            resized[0] = resized[0] / self.members as i64 * members as i64;
            let numel = resized.iter().product::<i64>();
            layout.push((name.clone(), resized, offset));
            offset += numel;
        }
        layout
    }

    /// The parameters of member `member` alone, a one-member leaf copy.
    pub fn member_params(&self, member: usize) -> Self {
        Self {
            flat: self
                .member_part(&self.flat.detach(), member)
                .set_requires_grad(true),
            layout: self.layout_for(1),
            members: 1,
        }
    }

    /// The tensor laid out like a population whose member p's tensor is `parts[p]`, each laid out
    /// like the one-member `one`.
    pub fn stack_parts(one: &FlatParams, parts: &[Tensor]) -> Tensor {
        assert_eq!(one.members, 1, "parts are laid out like one member");
        let mut pieces = Vec::new();
        for (_, shape, offset) in &one.layout {
            let numel = shape.iter().product::<i64>();
            pieces.extend(parts.iter().map(|p| p.detach().narrow(0, *offset, numel)));
        }
        tch::no_grad(|| Tensor::cat(&pieces, 0))
    }

    /// The parameters of a population made of one-member parameters `members` (same layout), a
    /// leaf copy.
    pub fn stacked(members: &[&FlatParams]) -> Self {
        let one = members[0];
        let flats: Vec<Tensor> = members.iter().map(|m| m.flat.shallow_clone()).collect();
        Self {
            flat: Self::stack_parts(one, &flats).set_requires_grad(true),
            layout: one.layout_for(members.len()),
            members: members.len(),
        }
    }
}

/// One member's values of `spec`, in storage order.
fn draw(spec: &ParamSpec, rng: &mut ChaCha8Rng) -> Vec<f32> {
    let numel: i64 = spec.block.iter().product();
    let bound = match spec.init {
        Init::Uniform(bound) => bound,
        Init::Constant(value) => return vec![value; numel as usize],
    };
    let values: Vec<f32> = (0..numel)
        .map(|_| rng.gen_range(-bound..bound) as f32)
        .collect();
    if !spec.drawn_transposed {
        return values;
    }
    let n = spec.block.len();
    let (rows, cols) = (spec.block[n - 2] as usize, spec.block[n - 1] as usize);
    let plane = rows * cols;
    let mut stored = vec![0.0; values.len()];
    for (block, drawn) in values.chunks(plane).enumerate() {
        for r in 0..rows {
            for c in 0..cols {
                stored[block * plane + r * cols + c] = drawn[c * rows + r];
            }
        }
    }
    stored
}

/// `bias + x · weight` for every member at once: `[P, B, in] → [P, B, out]`.
fn affine(x: &Tensor, weight: &Tensor, bias: &Tensor) -> Tensor {
    bias.baddbmm(x, weight, 1.0, 1.0)
}

/// Layer normalisation over the last axis: `(x − mean) / √(var + ε) · gain + bias`, the variance
/// the biased one (as `nn.LayerNorm`).
fn layer_norm(x: &Tensor, gain: &Tensor, bias: &Tensor) -> Tensor {
    let mean = x.mean_dim(-1, true, None);
    let centred = x - mean;
    let var = centred.square().mean_dim(-1, true, None);
    centred / (var + LAYER_NORM_EPS).sqrt() * gain + bias
}

/// Runs `f` on `x` with a member axis: a 2-D `x` is the only member, and the outputs lose the axis.
fn with_member_axis<const N: usize>(
    x: &Tensor,
    f: impl FnOnce(&Tensor) -> [Tensor; N],
) -> [Tensor; N] {
    if x.dim() == 2 {
        f(&x.unsqueeze(0)).map(|t| t.squeeze_dim(0))
    } else {
        f(x)
    }
}

/// The squashed-Gaussian policy networks of P members.
#[derive(Debug)]
pub struct PolicyNetwork {
    /// Parameters: `hidden.{k}.weight` `[P, in, out]`, `hidden.{k}.bias` `[P, 1, out]`, then `mean.*`
    /// and `log_std.*` alike.
    pub params: FlatParams,
    layers: usize,
    log_std_min: f64,
    log_std_max: f64,
}

/// A sampled action with its log-density.
#[derive(Debug)]
pub struct ActionSample {
    /// `a = tanh(μ + σ ε)`, shape `[P, B, act_dim]` (`[B, act_dim]` for a 2-D input).
    pub action: Tensor,
    /// `log π(a|s)`, shape `[P, B]` (`[B]`).
    pub log_prob: Tensor,
}

impl PolicyNetwork {
    /// Freshly initialised policy networks for `obs_dim → hidden… → act_dim`, member p drawn from
    /// `rngs[p]`.
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        log_std: (f64, f64),
        rngs: &mut [ChaCha8Rng],
        device: Device,
    ) -> Self {
        let mut specs = Vec::new();
        let mut fan_in = obs_dim;
        for (k, &width) in hidden.iter().enumerate() {
            specs.extend(linear_specs(&format!("hidden.{k}"), fan_in, width));
            fan_in = width;
        }
        specs.extend(linear_specs("mean", fan_in, act_dim));
        specs.extend(linear_specs("log_std", fan_in, act_dim));
        Self {
            params: FlatParams::init(specs, rngs, device),
            layers: hidden.len(),
            log_std_min: log_std.0,
            log_std_max: log_std.1,
        }
    }

    /// The same architecture with other parameters (one member's, or a stack of members').
    pub fn with_params(&self, params: FlatParams) -> Self {
        Self {
            params,
            layers: self.layers,
            log_std_min: self.log_std_min,
            log_std_max: self.log_std_max,
        }
    }

    /// `(μ(s), log σ(s))`, each `[P, B, act_dim]` for `obs` `[P, B, obs_dim]`.
    pub fn forward(&self, obs: &Tensor) -> (Tensor, Tensor) {
        let [mean, log_std] = with_member_axis(obs, |obs| {
            // Layout order: hidden.{k}.weight/bias for each k, then mean, then log_std.
            let p = self.params.views();
            let layer = |x: &Tensor, k: usize| affine(x, &p[2 * k], &p[2 * k + 1]);
            let mut h = obs.shallow_clone();
            for k in 0..self.layers {
                h = layer(&h, k).relu();
            }
            let log_std = layer(&h, self.layers + 1).clamp(self.log_std_min, self.log_std_max);
            [layer(&h, self.layers), log_std]
        });
        (mean, log_std)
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

    /// `log π(a|s)` of given actions, `[P, B]`, from their pre-squash values `â = atanh(a)` and the
    /// change-of-variables term `Σ_d log(1 − a_d²)` ([`ExpertActions`] computes both once).
    pub fn log_density(&self, obs: &Tensor, pre_squash: &Tensor, log_det: &Tensor) -> Tensor {
        let (mean, log_std) = self.forward(obs);
        let z = (pre_squash - mean) / log_std.exp();
        let gaussian = (z.square() * -0.5 - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln())
            .sum_dim_intlist(-1, false, None);
        gaussian - log_det
    }

    /// Member 0's network in `common`'s policy weight format (what actors load for inference).
    pub fn export(&self) -> Vec<NamedTensor> {
        self.export_member(0)
    }

    /// Member `member`'s network in `common`'s policy weight format: weights `[out, in]`, biases
    /// `[out]`, and the log-σ bounds.
    pub fn export_member(&self, member: usize) -> Vec<NamedTensor> {
        let mut out: Vec<NamedTensor> = self
            .params
            .layout
            .iter()
            .map(|(name, _, _)| {
                let block = self.params.member(name, member).squeeze_dim(0);
                let tensor = if name.ends_with(".weight") {
                    block.tr()
                } else {
                    block.view([-1])
                };
                to_named(name, &tensor)
            })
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

/// ε of the critics' layer normalisation (PyTorch's `nn.LayerNorm` default).
const LAYER_NORM_EPS: f64 = 1e-5;

/// The twin critics `Q_φ1, Q_φ2` of P members as one batched MLP.
#[derive(Debug)]
pub struct TwinCritic {
    /// Parameters: `layer.{k}.weight` `[2P, in, out]` and `layer.{k}.bias` `[2P, 1, out]`; the last
    /// layer has `out = 1`. With layer normalisation, each hidden layer also has
    /// `layer.{k}.norm.gain` and `layer.{k}.norm.bias` `[2P, 1, out]` (starting at 1 and 0).
    pub params: FlatParams,
    layers: usize,
    layer_norm: bool,
}

impl TwinCritic {
    /// Freshly initialised twin critics on `[s, a]` of width `obs_dim + act_dim`, member p drawn
    /// from `rngs[p]`; with `layer_norm`, every hidden layer is Linear → LayerNorm → ReLU (RLPD's
    /// critics), the output layer stays linear. The weights drawn do not depend on `layer_norm`.
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        layer_norm: bool,
        rngs: &mut [ChaCha8Rng],
        device: Device,
    ) -> Self {
        let mut specs = Vec::new();
        let mut fan_in = obs_dim + act_dim;
        for (k, &width) in hidden.iter().chain(std::iter::once(&1)).enumerate() {
            let bound = 1.0 / (fan_in as f64).sqrt();
            let spec = |name: String, block: Vec<i64>, init: Init| ParamSpec {
                name,
                block,
                init,
                drawn_transposed: false,
            };
            let (full, row) = (
                vec![2, fan_in as i64, width as i64],
                vec![2, 1, width as i64],
            );
            specs.push(spec(
                format!("layer.{k}.weight"),
                full,
                Init::Uniform(bound),
            ));
            specs.push(spec(
                format!("layer.{k}.bias"),
                row.clone(),
                Init::Uniform(bound),
            ));
            if layer_norm && k < hidden.len() {
                let gain = Init::Constant(1.0);
                specs.push(spec(format!("layer.{k}.norm.gain"), row.clone(), gain));
                specs.push(spec(
                    format!("layer.{k}.norm.bias"),
                    row,
                    Init::Constant(0.0),
                ));
            }
            fan_in = width;
        }
        Self {
            params: FlatParams::init(specs, rngs, device),
            layers: hidden.len() + 1,
            layer_norm,
        }
    }

    /// A copy with the same values, for the target critics.
    pub fn target_copy(&self) -> Self {
        self.with_params(self.params.detached_copy())
    }

    /// The same architecture with other parameters (one member's, or a stack of members').
    pub fn with_params(&self, params: FlatParams) -> Self {
        Self {
            params,
            layers: self.layers,
            layer_norm: self.layer_norm,
        }
    }

    /// `Q_k(s, a)` for k = 1, 2: shape `[P, 2, B]` for inputs `[P, B, …]` (`[2, B]` for 2-D ones).
    pub fn forward(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        let [q] = with_member_axis(obs, |obs| {
            let action = if action.dim() == 2 {
                action.unsqueeze(0)
            } else {
                action.shallow_clone()
            };
            let x = Tensor::cat(&[obs, &action], -1);
            let [members, batch, width] = x.size()[..] else {
                unreachable!("a [P, B, width] input")
            };
            let mut h = x
                .unsqueeze(1)
                .expand([members, 2, batch, width], false)
                .reshape([2 * members, batch, width]);
            let views = self.params.views();
            let mut p = views.iter();
            let mut next = || p.next().expect("a parameter of every layer");
            for k in 0..self.layers {
                h = affine(&h, next(), next());
                if k + 1 < self.layers {
                    if self.layer_norm {
                        h = layer_norm(&h, next(), next());
                    }
                    h = h.relu();
                }
            }
            [h.view([members, 2, batch])]
        });
        q
    }

    /// Folds an affine output map `Q ← σ Q + μ` into the last layer (`W ← σ W`, `b ← σ b + μ`) of
    /// every member.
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

/// The weight and bias specs of one `nn.Linear`-like layer of the policy (`[1, in, out]` weights
/// drawn `[out, in]`).
fn linear_specs(name: &str, fan_in: usize, fan_out: usize) -> [ParamSpec; 2] {
    let bound = 1.0 / (fan_in as f64).sqrt();
    [
        ParamSpec {
            name: format!("{name}.weight"),
            block: vec![1, fan_in as i64, fan_out as i64],
            init: Init::Uniform(bound),
            drawn_transposed: true,
        },
        ParamSpec {
            name: format!("{name}.bias"),
            block: vec![1, 1, fan_out as i64],
            init: Init::Uniform(bound),
            drawn_transposed: false,
        },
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
        let policy = PolicyNetwork::new(
            5,
            3,
            &[16, 16],
            (-20.0, 2.0),
            std::slice::from_mut(&mut rng),
            Device::Cpu,
        );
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

        let mut critic = TwinCritic::new(
            5,
            3,
            &[16, 16],
            false,
            std::slice::from_mut(&mut rng),
            Device::Cpu,
        );
        let act = s.action.detach();
        let before = critic.forward(&obs, &act);
        assert_eq!(before.size(), [2, 7]);
        critic.fold_output_affine(3.0, -2.0);
        let after = critic.forward(&obs, &act);
        assert!(after.allclose(&(before * 3.0 - 2.0), 1e-5, 1e-5, false));
    }

    #[test]
    fn each_member_of_a_population_is_the_network_its_seed_builds_alone() {
        let seeds = [5u64, 9, 11];
        let mut rngs: Vec<ChaCha8Rng> = seeds
            .iter()
            .map(|&s| ChaCha8Rng::seed_from_u64(s))
            .collect();
        let policies = PolicyNetwork::new(6, 2, &[8, 8], (-20.0, 2.0), &mut rngs, Device::Cpu);
        let critics = TwinCritic::new(6, 2, &[8, 8], false, &mut rngs, Device::Cpu);
        let obs = Tensor::randn([3, 4, 6], (Kind::Float, Device::Cpu));
        let act = Tensor::randn([3, 4, 2], (Kind::Float, Device::Cpu)).tanh();
        let (mean, _) = policies.forward(&obs);
        let q = critics.forward(&obs, &act);
        assert_eq!(q.size(), [3, 2, 4]);
        for (p, &seed) in seeds.iter().enumerate() {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let alone = PolicyNetwork::new(
                6,
                2,
                &[8, 8],
                (-20.0, 2.0),
                std::slice::from_mut(&mut rng),
                Device::Cpu,
            );
            let critic = TwinCritic::new(
                6,
                2,
                &[8, 8],
                false,
                std::slice::from_mut(&mut rng),
                Device::Cpu,
            );
            assert_eq!(alone.export(), policies.export_member(p), "member {p}");
            let member_obs = obs.get(p as i64);
            assert!(alone.forward(&member_obs).0.equal(&mean.get(p as i64)));
            assert!(critic
                .forward(&member_obs, &act.get(p as i64))
                .equal(&q.get(p as i64)));
        }
        // The exported weight is nn.Linear's [out, in]: row j holds output j's weights.
        let exported = policies.export_member(1);
        let w = exported
            .iter()
            .find(|t| t.name == "hidden.0.weight")
            .unwrap();
        assert_eq!(w.shape, [8, 6]);
    }

    #[test]
    fn layer_normalised_critics_normalise_each_hidden_layer_and_draw_the_same_weights() {
        let critic = |layer_norm: bool| {
            let mut rng = ChaCha8Rng::seed_from_u64(4);
            TwinCritic::new(
                5,
                3,
                &[16, 16],
                layer_norm,
                std::slice::from_mut(&mut rng),
                Device::Cpu,
            )
        };
        let (plain, normed) = (critic(false), critic(true));
        for name in ["layer.0.weight", "layer.1.bias", "layer.2.weight"] {
            assert!(
                plain.params.get(name).equal(&normed.params.get(name)),
                "{name}"
            );
        }
        assert!(normed
            .params
            .get("layer.1.norm.gain")
            .equal(&Tensor::ones([2, 1, 16], (Kind::Float, Device::Cpu))));
        let obs = Tensor::randn([7, 5], (Kind::Float, Device::Cpu));
        let act = Tensor::randn([7, 3], (Kind::Float, Device::Cpu)).tanh();
        // By hand: Linear → LayerNorm (gain 1, bias 0 at the start) → ReLU, twice, then Linear.
        let x = Tensor::cat(&[&obs, &act], -1)
            .unsqueeze(0)
            .expand([2, 7, 8], false);
        let mut h = x.shallow_clone();
        for k in 0..2 {
            let w = plain.params.get(&format!("layer.{k}.weight"));
            let b = plain.params.get(&format!("layer.{k}.bias"));
            let z = b.baddbmm(&h, &w, 1.0, 1.0);
            let mean = z.mean_dim(-1, true, None);
            let var = (&z - &mean).square().mean_dim(-1, true, None);
            h = ((&z - &mean) / (var + 1e-5).sqrt()).relu();
        }
        let w = plain.params.get("layer.2.weight");
        let b = plain.params.get("layer.2.bias");
        let by_hand = b.baddbmm(&h, &w, 1.0, 1.0).view([2, 7]);
        assert!(normed
            .forward(&obs, &act)
            .allclose(&by_hand, 1e-5, 1e-5, false));
        // A normalised layer does not see a scale of its inputs' weights; a plain one does.
        let scaled = |net: &TwinCritic| {
            let copy = net.with_params(net.params.detached_copy());
            tch::no_grad(|| {
                let _ = copy.params.get("layer.0.weight").g_mul_scalar_(10.0);
                let _ = copy.params.get("layer.0.bias").g_mul_scalar_(10.0);
            });
            copy.forward(&obs, &act)
        };
        assert!(scaled(&normed).allclose(&normed.forward(&obs, &act), 1e-4, 1e-4, false));
        assert!(!scaled(&plain).allclose(&plain.forward(&obs, &act), 1e-2, 1e-2, false));
    }
}
