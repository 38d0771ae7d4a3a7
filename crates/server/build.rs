//! Compiles `proto/platoon/v1/car_following.proto` with protox (no `protoc` needed) and writes the
//! descriptor set that gRPC reflection serves.

use prost::Message;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Read at run time, not baked in with `env!`: cargo reuses one compiled build script for
    // every checkout that shares a target folder, and a baked-in path made a second checkout
    // compile the first one's .proto (seen: "/tmp/clonetest/…/car_following.proto is not in any
    // include path" once that clone was gone).
    let proto_root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR")?).join("../../proto");
    let file = proto_root.join("platoon/v1/car_following.proto");
    // Relative to the package root, so that cargo checks the .proto of the checkout it builds:
    // an absolute path made one clone's build reuse another clone's generated code from a
    // target folder they share (seen: a proto change not picked up from a second checkout).
    println!("cargo:rerun-if-changed=../../proto/platoon/v1/car_following.proto");
    let fds = protox::compile([&file], [&proto_root])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(out.join("platoon_descriptor.bin"), fds.encode_to_vec())?;
    tonic_prost_build::configure()
        .build_client(true)
        .build_server(true)
        .compile_fds(fds)?;
    Ok(())
}
