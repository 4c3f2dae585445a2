//! Makes the learner's binaries, tests and benchmarks find libtorch without `LD_LIBRARY_PATH`.
//!
//! tch's link flags stop at the `torch-sys` crate: a downstream binary does not record where libtorch
//! lives, so we add an rpath to the libtorch library folder. On a CUDA set-up there is a second trap:
//! no symbol of `libtorch_cuda` is used directly, so the linker's `--as-needed` drops it and CUDA is then
//! silently unavailable. When the CUDA libraries are installed beside libtorch (the full
//! `WINDFARM_TORCH=cuda` bootstrap), we link `libtorch_cuda` with `--no-as-needed`. The lean CPU set-up
//! lacks cuBLAS and friends, so there the CUDA library must stay unlinked.

use std::path::Path;

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    let Ok(lib_dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") else {
        println!("cargo:warning=torch-sys did not report its libtorch folder; no rpath added");
        return;
    };
    println!("cargo:rustc-link-arg=-Wl,-rpath,{lib_dir}");
    let lib_dir = Path::new(&lib_dir);
    if lib_dir.join("libtorch_cuda.so").exists() && cuda_libraries_installed(lib_dir) {
        println!("cargo:rustc-link-arg=-Wl,--no-as-needed");
        println!("cargo:rustc-link-arg=-L{}", lib_dir.display());
        println!("cargo:rustc-link-arg=-ltorch_cuda");
        println!("cargo:rustc-link-arg=-Wl,--as-needed");
    }
}

/// Whether cuBLAS, which `libtorch_cuda` needs, sits in the NVIDIA wheels beside torch
/// (`site-packages/nvidia/**/libcublas.so*`).
fn cuda_libraries_installed(lib_dir: &Path) -> bool {
    let nvidia = lib_dir.join("../../nvidia");
    println!("cargo:rerun-if-changed={}", nvidia.display());
    contains_file_starting_with(&nvidia, "libcublas.so", 3)
}

fn contains_file_starting_with(dir: &Path, prefix: &str, depth: usize) -> bool {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return false;
    };
    entries.flatten().any(|entry| {
        let path = entry.path();
        if path.is_dir() {
            depth > 0 && contains_file_starting_with(&path, prefix, depth - 1)
        } else {
            entry.file_name().to_string_lossy().starts_with(prefix)
        }
    })
}
