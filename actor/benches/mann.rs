//! Mann box benchmark: seconds (wall and CPU) and peak memory to generate the default box
//! (4096, 128, 32) and the reference size (4096, 512, 64), and nanoseconds per `velocity_at`.
//!
//! Run with `cargo bench -p actor --bench mann`. Each generation runs in a child process (this
//! executable again, with `MANN_BENCH_CHILD=N1,N2,N3`), so its peak resident memory (`VmHWM` from
//! `/proc/self/status`) is its own. `MANN_BENCH_SIZES=default` skips the reference size.

use actor::physics::turbulence::{BoxSpec, TurbulenceBox};
use std::hint::black_box;
use std::process::Command;
use std::time::Instant;

const CHILD_VAR: &str = "MANN_BENCH_CHILD";

/// Peak resident set size of this process in MiB, from `/proc/self/status`.
fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kib = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .unwrap_or(f64::NAN);
    kib / 1024.0
}

/// User + system CPU seconds of this process, from `/proc/self/stat` (USER_HZ = 100).
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after_name = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // Fields 14 and 15 of stat (utime, stime) are 12 and 13 after the name.
    (ticks(11) + ticks(12)) / 100.0
}

fn child(n: [usize; 3]) {
    let spec = BoxSpec {
        n,
        ..BoxSpec::default()
    };
    let (t0, c0) = (Instant::now(), cpu_s());
    let b = TurbulenceBox::generate(&spec).expect("generation");
    let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_s() - c0);
    black_box(b.component(0)[0]);
    println!("{wall} {cpu} {}", peak_rss_mib());
}

fn lookups() {
    let b = TurbulenceBox::generate(&BoxSpec::default()).expect("generation");
    let [lx, ly, lz] = b.lengths_m();
    let count = 10_000_000u64;
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let points: Vec<[f64; 3]> = (0..4096)
        .map(|_| [next() * 3.0 * lx - lx, next() * ly, next() * lz])
        .collect();
    let t0 = Instant::now();
    let mut acc = 0.0f32;
    for i in 0..count {
        let p = points[(i % 4096) as usize];
        let v = b.velocity_at(black_box(p[0] + i as f64 * 1e-3), p[1], p[2]);
        acc += v[0] + v[1] + v[2];
    }
    let random_ns = t0.elapsed().as_secs_f64() * 1e9 / count as f64;
    // The simulator's pattern: ~100 rotor and particle points per step, the box swept by U dt.
    let rotor: Vec<[f64; 3]> = (0..100)
        .map(|i| [900.0 * (i / 25) as f64, 1000.0 + 3.0 * i as f64, 119.0])
        .collect();
    let t0 = Instant::now();
    let steps = count / rotor.len() as u64;
    for step in 0..steps {
        for p in &rotor {
            let v = b.swept_velocity_at(black_box(p[0]), p[1], p[2], step as f64 * 5.0, 10.0);
            acc += v[0] + v[1] + v[2];
        }
    }
    let swept_ns = t0.elapsed().as_secs_f64() * 1e9 / (steps * rotor.len() as u64) as f64;
    black_box(acc);
    println!("velocity_at (default box): {random_ns:.1} ns per lookup at random points, {swept_ns:.1} ns swept (100 points per step)");
}

fn main() {
    if let Ok(n) = std::env::var(CHILD_VAR) {
        let n: Vec<usize> = n.split(',').map(|v| v.parse().expect("N1,N2,N3")).collect();
        child([n[0], n[1], n[2]]);
        return;
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("Mann box generation ({threads} threads; Δ = (D/20, D/10, D/10), spectral scaling, correction on)");
    let mut sizes = vec![("default", [4096usize, 128, 32])];
    if std::env::var("MANN_BENCH_SIZES").as_deref() != Ok("default") {
        sizes.push(("reference", [4096, 512, 64]));
    }
    let exe = std::env::current_exe().expect("own executable");
    for (name, n) in sizes {
        let out = Command::new(&exe)
            .env(CHILD_VAR, format!("{},{},{}", n[0], n[1], n[2]))
            .output()
            .expect("child runs");
        assert!(
            out.status.success(),
            "child failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        let v: Vec<f64> = text
            .split_whitespace()
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        println!(
            "{name} {n:?}: {:.2} s wall, {:.2} CPU-s, peak RSS {:.0} MiB",
            v[0], v[1], v[2]
        );
    }
    lookups();
}
