//! Makes the learner's binaries, tests and benchmarks find libtorch without `LD_LIBRARY_PATH`.
//!
//! tch's link flags stop at the `torch-sys` crate: a downstream binary neither records where libtorch
//! lives nor keeps `libtorch_cuda` (the linker's `--as-needed` drops it, since no symbol of it is used
//! directly, and then CUDA is silently unavailable). We add an rpath to the libtorch library folder and
//! link `libtorch` with `--no-as-needed`, which pulls in `libtorch_cuda` wherever it exists.

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    let Ok(lib_dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") else {
        println!("cargo:warning=torch-sys did not report its libtorch folder; no rpath added");
        return;
    };
    println!("cargo:rustc-link-arg=-Wl,-rpath,{lib_dir}");
    println!("cargo:rustc-link-arg=-Wl,--no-as-needed");
    println!("cargo:rustc-link-arg=-L{lib_dir}");
    println!("cargo:rustc-link-arg=-ltorch");
}
