//! Criterion benchmarks of the learner core (issue 4): SAC updates at batch 256 with obs 24 and
//! action 4, on 1 thread and on all threads (and CUDA when available), and policy behaviour-cloning
//! epochs on 50 synthetic demonstration episodes of 178 steps, and batch-1 inference of the exported
//! policy in `common`. Each group's throughput prints as elements (updates, epochs, actions) per second.

use common::policy::MlpPolicy;
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use learner::bench::{synthetic_demos, synthetic_replay};
use learner::trainer::bc::{pretrain_policy, PolicyBcConfig};
use learner::trainer::sac::{Sac, SacConfig};
use learner::trainer::torch_setup;
use tch::Device;

fn sac_updates(c: &mut Criterion) {
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut settings = vec![
        ("cpu/1-thread", 1, Device::Cpu),
        (
            if all > 1 {
                "cpu/all-threads"
            } else {
                "cpu/all-threads(=1)"
            },
            all,
            Device::Cpu,
        ),
    ];
    if tch::Cuda::is_available() {
        settings.push(("cuda", 1, Device::Cuda(0)));
    }
    let mut group = c.benchmark_group("sac_update_batch256_obs24_act4");
    group.throughput(Throughput::Elements(1));
    // On a busy machine the multi-threaded case can take ~100 ms per update (OpenMP oversubscription).
    group.sample_size(20);
    for (label, threads, device) in settings {
        torch_setup::set_threads(threads);
        let mut replay = synthetic_replay(24, 4, 10_000, 1);
        let mut sac = Sac::new(SacConfig::default(), 24, 4, device);
        group.bench_function(label, |b| {
            b.iter(|| sac.update(&replay.sample(256).expect("full buffer")))
        });
    }
    group.finish();
}

fn bc_epochs(c: &mut Criterion) {
    torch_setup::set_threads(1);
    let demos = synthetic_demos(50, 178, 24, 4, 2);
    let config = PolicyBcConfig {
        max_epochs: 1,
        patience: usize::MAX,
        ..PolicyBcConfig::default()
    };
    let mut sac = Sac::new(SacConfig::default(), 24, 4, Device::Cpu);
    let mut group = c.benchmark_group("bc_policy_epoch_50x178");
    group.throughput(Throughput::Elements(1));
    group.sample_size(10);
    group.bench_function("cpu/1-thread", |b| {
        b.iter(|| {
            pretrain_policy(&mut sac.policy, &demos, &config, Device::Cpu, &|| true)
                .expect("bc epoch")
        })
    });
    group.finish();
}

/// Batch-1 inference of the exported policy with `common`'s nalgebra forward pass (what actors
/// run).
fn policy_inference(c: &mut Criterion) {
    let sac = Sac::new(SacConfig::default(), 24, 4, Device::Cpu);
    let mut policy = MlpPolicy::from_tensors(&sac.policy.export()).expect("exported policy loads");
    let obs: Vec<f32> = (0..24).map(|i| (i as f32 / 12.0) - 1.0).collect();
    let mut group = c.benchmark_group("policy_inference_nalgebra_24_256_256_4");
    group.throughput(Throughput::Elements(1));
    group.bench_function("deterministic", |b| {
        b.iter(|| policy.act_deterministic(black_box(&obs))[0])
    });
    group.finish();
}

criterion_group!(benches, sac_updates, bc_epochs, policy_inference);
criterion_main!(benches);
