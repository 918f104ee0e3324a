//! Integration tests of rmuq-server over real loopback TCP: each test starts
//! its own server on port 0 with its own database.

mod support;

#[path = "../../../tests/support/python.rs"]
mod python;

mod bounds;
mod create_watch;
mod python_client;
mod requests;
mod restart;
mod scheduling;
mod services;
mod store_failures;
mod validation;
mod watchers;
