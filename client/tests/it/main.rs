//! The command line's and the client library's integration tests, one
//! module per concept, in one test binary: one link of the client, the
//! server and their dependencies instead of one per file.

mod common;
#[path = "../../../tests/support/fixtures.rs"]
mod fixtures;
#[path = "../../../tests/support/python.rs"]
mod python;

mod addresses;
mod dashboard;
mod docs;
mod evaluate;
mod library;
mod local;
mod model;
mod plot;
mod precision;
mod python_package;
mod rate_limit;
mod server;
mod streams;
mod urdf;
mod users;
