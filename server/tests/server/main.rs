//! Integration tests of rmuq-server over real loopback TCP and Unix
//! sockets: each test starts its own server on port 0, with its socket and
//! database in a temporary directory.

mod postgres;
mod support;

#[path = "../../../tests/support/fixtures.rs"]
mod fixtures;
#[path = "../../../tests/support/python.rs"]
mod python;

mod bounds;
mod cluster;
mod create_watch;
mod dashboard;
mod deploy;
mod engine_failures;
mod identity;
mod metrics;
mod python_client;
mod python_package;
mod requests;
mod restart;
mod scheduling;
mod services;
mod store_conformance;
mod store_failures;
mod tls;
mod validation;
mod watchers;
mod work;
