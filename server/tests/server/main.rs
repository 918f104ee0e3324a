//! Integration tests of rmuq-server over real loopback TCP: each test starts
//! its own server on port 0 with its own database.

mod support;

mod create_watch;
mod requests;
mod restart;
mod scheduling;
mod services;
mod validation;
mod watchers;
