//! The parameter store of the SAC networks: named tensors of P members (the agents of a
//! population) in one flat leaf tensor, so that one gradient call yields one flat gradient and an
//! Adam or Polyak step is a few tensor operations for the whole population. Tensors are drawn from
//! each member's own seeded stream in a single agent's order (PyTorch's `nn.Linear` default
//! initialisation), so a member starts where a single agent with its seed starts.

use common::policy::NamedTensor;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Tensor};

/// One parameter tensor of one member, as [`FlatParams::init`] draws it.
pub(super) struct ParamSpec {
    /// The tensor's name (`layer.weight`, `layer.bias`).
    pub(super) name: String,
    /// The member's block, `[k, …]`: `k` = 1 for the policy, 2 for the twin critics.
    pub(super) block: Vec<i64>,
    /// How its values start.
    pub(super) init: Init,
    /// Drawn in the order of the block's last two axes swapped (a `[k, in, out]` block drawn as
    /// `nn.Linear`'s `[out, in]` weight).
    pub(super) drawn_transposed: bool,
}

/// How a parameter tensor starts.
#[derive(Clone, Copy)]
pub(super) enum Init {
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
    pub(super) fn init(specs: Vec<ParamSpec>, rngs: &mut [ChaCha8Rng], device: Device) -> Self {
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

    /// The tensors' names, in storage order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.layout.iter().map(|(name, _, _)| name.as_str())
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

/// The weight and bias specs of one `nn.Linear`-like layer of the policy (`[1, in, out]` weights
/// drawn `[out, in]`).
pub(super) fn linear_specs(name: &str, fan_in: usize, fan_out: usize) -> [ParamSpec; 2] {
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
