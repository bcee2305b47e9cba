//! Compiles proto/lvcal.proto with protox (pure Rust): no system protoc is needed.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto/lvcal.proto");
    let fds = protox::compile(["proto/lvcal.proto"], ["proto"])?;
    tonic_prost_build::configure().compile_fds(fds)?;
    Ok(())
}
