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
use rand_chacha::ChaCha8Rng;
use tch::{Device, Tensor};

use super::params::{linear_specs, to_named, FlatParams, Init, ParamSpec};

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
    action_dead_band: f64,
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
            action_dead_band: 0.0,
        }
    }

    /// The same networks, exported with the dead band `band` (`[sac] action_dead_band`): whoever
    /// runs an exported policy sends the actions smaller than `band` in magnitude as 0.
    pub fn with_dead_band(mut self, band: f64) -> Self {
        self.action_dead_band = band;
        self
    }

    /// The same architecture with other parameters (one member's, or a stack of members').
    pub fn with_params(&self, params: FlatParams) -> Self {
        Self {
            params,
            layers: self.layers,
            log_std_min: self.log_std_min,
            log_std_max: self.log_std_max,
            action_dead_band: self.action_dead_band,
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
    /// `[out]`, the log-σ bounds, and the dead band where there is one.
    pub fn export_member(&self, member: usize) -> Vec<NamedTensor> {
        let mut out: Vec<NamedTensor> = self
            .params
            .names()
            .map(|name| {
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
        if self.action_dead_band > 0.0 {
            out.push(NamedTensor {
                name: common::policy::DEAD_BAND_TENSOR.into(),
                shape: vec![1],
                data: vec![self.action_dead_band as f32],
            });
        }
        out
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use tch::Kind;

    #[test]
    fn an_exported_policy_carries_its_dead_band_to_whoever_runs_it() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let plain = PolicyNetwork::new(
            5,
            3,
            &[16],
            (-20.0, 2.0),
            std::slice::from_mut(&mut rng),
            Device::Cpu,
        );
        let loaded = |p: &PolicyNetwork| common::policy::MlpPolicy::from_tensors(&p.export());
        assert_eq!(loaded(&plain).unwrap().dead_band(), 0.0, "none by default");
        let banded = plain.with_dead_band(0.1);
        assert_eq!(loaded(&banded).unwrap().dead_band(), 0.1);
    }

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
