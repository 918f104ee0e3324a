//! The rmuq command line and client library.
//!
//! The library is what the `rmuq` binary is made of, so that a Rust program
//! (a design-optimisation loop, a test) gets the same behaviour as the
//! command line: [`local`] runs a study in-process, [`output`] writes the
//! files of a run, [`results`] reads them back and [`figures`] draws them.

pub mod blocking;
pub mod cli;
pub mod client;
pub mod embedded;
pub mod error;
pub mod figures;
pub mod local;
pub mod output;
pub mod progress;
pub mod record;
pub mod results;
pub mod study_file;

pub use error::{Error, Result};
