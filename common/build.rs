//! Compiles the wire contract in `proto/windfarm/v1/` with tonic-build, using the vendored protoc
//! so that no system protoc is needed.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let protoc = protoc_bin_vendored::protoc_bin_path()?;
    // SAFETY: build scripts are single-threaded; prost-build reads PROTOC from the environment.
    unsafe { std::env::set_var("PROTOC", protoc) };
    let proto_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../proto");
    let learner_proto = proto_dir.join("windfarm/v1/learner.proto");
    println!("cargo:rerun-if-changed={}", proto_dir.display());
    println!("cargo:rerun-if-changed={}", learner_proto.display());
    tonic_prost_build::configure().compile_protos(&[learner_proto], &[proto_dir])?;
    Ok(())
}
