//! rmuq's gRPC API (package `rmuq.v1`): the generated types, the tonic
//! client and server of the `Studies` service, and the one conversion
//! between them and the core's types.
//!
//! This crate sits between the core and the network, as `console-api` does
//! for tokio-console: the server and the CLI both depend on it, so a study
//! file, a request and a stored study always mean the same thing. Everything
//! that turns a core type into a message (or back) is in [`convert`]; the
//! error model shared by server and clients is in [`error`].

pub mod convert;
pub mod error;

/// The generated messages and services of `rmuq.v1`.
#[allow(clippy::all)]
pub mod v1 {
    tonic::include_proto!("rmuq.v1");
}

pub use convert::ConvertError;
pub use v1::studies_client::StudiesClient;
pub use v1::studies_server::{Studies, StudiesServer};

/// The encoded `FileDescriptorSet` of `rmuq.v1` and its imports, for server
/// reflection.
pub const FILE_DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/rmuq_descriptor.bin"));

/// The metadata header that names the owner of a request.
pub const OWNER_HEADER: &str = "x-rmuq-owner";

/// The owner of a request without an owner header.
pub const DEFAULT_OWNER: &str = "anonymous";

/// The prefix of a study's resource name (`studies/{id}`).
pub const STUDY_PREFIX: &str = "studies/";

#[cfg(test)]
mod tests {
    use prost::Message;

    #[test]
    fn descriptor_set_holds_the_service_and_its_imports() {
        let fds = prost_types::FileDescriptorSet::decode(super::FILE_DESCRIPTOR_SET).unwrap();
        let names: Vec<&str> = fds.file.iter().map(|f| f.name()).collect();
        for want in
            ["rmuq/v1/studies.proto", "rmuq/v1/study.proto", "google/rpc/status.proto", "google/protobuf/any.proto"]
        {
            assert!(names.contains(&want), "{want} in {names:?}");
        }
        let studies = fds.file.iter().find(|f| f.name() == "rmuq/v1/studies.proto").unwrap();
        assert_eq!(studies.service[0].name(), "Studies");
        assert_eq!(studies.service[0].method.len(), 8);
    }
}
