//! Compiles the wire contract in `proto/windfarm/v1/` (the learner's service and the environment
//! service, one package) with tonic-build, using the vendored protoc so that no system protoc is
//! needed.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let protoc = protoc_bin_vendored::protoc_bin_path()?;
    // SAFETY: build scripts are single-threaded; prost-build reads PROTOC from the environment.
    unsafe { std::env::set_var("PROTOC", protoc) };
    let proto_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../proto");
    let files = ["learner.proto", "env.proto"].map(|name| proto_dir.join("windfarm/v1").join(name));
    println!("cargo:rerun-if-changed={}", proto_dir.display());
    for file in &files {
        println!("cargo:rerun-if-changed={}", file.display());
    }
    tonic_prost_build::configure().compile_protos(&files, &[proto_dir])?;
    Ok(())
}
