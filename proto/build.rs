//! Generates the Rust types and the tonic client and server for
//! `proto/rmuq/v1/*.proto` with `protox`, a pure-Rust protobuf compiler, so
//! that a fresh machine builds with cargo alone (no system `protoc`). The
//! same descriptor set is written out for server reflection.

use std::path::PathBuf;

use prost::Message;

const PROTOS: [&str; 5] = [
    "rmuq/v1/study.proto",
    "rmuq/v1/stats.proto",
    "rmuq/v1/evaluation.proto",
    "rmuq/v1/studies.proto",
    "rmuq/v1/part.proto",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR")?);
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    let files: Vec<PathBuf> = PROTOS.iter().map(|p| root.join(p)).collect();
    let fds = protox::compile(&files, [&root])?;
    std::fs::write(out.join("rmuq_descriptor.bin"), fds.encode_to_vec())?;
    tonic_prost_build::configure()
        // One google.rpc.Status type across the stack: the one tonic-types
        // already uses for rich errors.
        .extern_path(".google.rpc", "::tonic_types::pb")
        // Ordered maps encode deterministically: equal studies are equal
        // bytes, which is what the server compares for idempotent creates.
        .btree_map(".")
        .compile_fds(fds)?;
    for dir in ["rmuq/v1", "google/rpc"] {
        println!("cargo:rerun-if-changed={}", root.join(dir).display());
    }
    Ok(())
}
