//! rmuq's gRPC API (package `rmuq.v1`).
