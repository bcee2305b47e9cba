//! Generated gRPC code for the coordinator ↔ worker protocol (package `lvcal.v1`); the schema
//! of the objectives it carries is `lvcal_core::calibration::objective::SCHEMA`.

/// Messages and the `Worker` service.
pub mod v1 {
    tonic::include_proto!("lvcal.v1");
}

pub mod rendezvous;
