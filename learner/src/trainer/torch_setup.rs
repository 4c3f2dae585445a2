//! libtorch process settings: intra-op threads and the compute device.

/// Sets libtorch's intra-op thread count. Use 1 when several processes share the cores:
/// oversubscribed OpenMP ran 3–8x slower on a 2-core machine.
pub fn set_threads(threads: usize) {
    tch::set_num_threads(threads.max(1) as i32);
}

/// The device to train on: CUDA when asked for and available, else the CPU.
pub fn device(prefer_cuda: bool) -> tch::Device {
    if prefer_cuda && tch::Cuda::is_available() {
        tch::Device::Cuda(0)
    } else {
        tch::Device::Cpu
    }
}

#[cfg(test)]
mod tests {
    use tch::{nn, nn::Module, nn::OptimizerConfig, Device, Kind, Tensor};

    /// A few Adam steps on a tiny linear regression must really lower the loss: proves that
    /// libtorch is linked, computes gradients and that the optimiser updates the weights.
    #[test]
    fn adam_lowers_the_loss_of_a_tiny_regression() {
        tch::manual_seed(0);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = nn::linear(vs.root(), 3, 1, Default::default());
        let x = Tensor::randn([64, 3], (Kind::Float, Device::Cpu));
        let w = Tensor::from_slice(&[1.5f32, -2.0, 0.5]).view([3, 1]);
        let y = x.matmul(&w) + 0.3;
        let mut opt = nn::Adam::default().build(&vs, 0.05).unwrap();
        let loss_of = |net: &nn::Linear| net.forward(&x).mse_loss(&y, tch::Reduction::Mean);
        let initial = loss_of(&net).double_value(&[]);
        for _ in 0..50 {
            let loss = loss_of(&net);
            opt.backward_step(&loss);
        }
        let last = loss_of(&net).double_value(&[]);
        assert!(last < 0.1 * initial, "loss {initial} -> {last}");
    }
}
