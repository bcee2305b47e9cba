//! Generated gRPC code for the coordinator ↔ worker protocol (package `lvcal.v1`).

/// Version of the model schema this protocol carries.
pub const MODEL_SCHEMA: u32 = 1;

/// Messages and the `Worker` service.
pub mod v1 {
    tonic::include_proto!("lvcal.v1");
}
