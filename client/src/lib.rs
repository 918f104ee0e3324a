//! The rmuq command line and client library.
//!
//! The library is what the `rmuq` binary is made of, so that a Rust program
//! (a design-optimisation loop, a test) gets the same behaviour as the
//! command line:
//!
//! - [`client`]: the async client of the `rmuq.v1.Studies` service (deadlines
//!   on unary calls, a watch that resumes after a dropped connection), and
//!   [`blocking`], the same for plain loops: `client.run(&study)?`, with
//!   [`rate_limit`], how a request refused by the server's rate limit waits;
//! - [`local`]: a study run in this process, the reference a server run is
//!   compared against byte for byte;
//! - [`output`] writes the files of a run window by window, [`results`] reads
//!   them back and [`figures`] draws the paper's figures from them;
//! - [`losses`]: how lost samples are reported, and when they fail a run;
//! - [`progress`] shows a run as it goes, on stderr, and [`eta`] estimates
//!   the time it has left;
//! - [`embedded`]: the server started in-process when `rmuq run` finds none;
//! - [`cli`]: argument parsing and the thin commands over all of the above.

pub mod blocking;
pub mod cli;
pub mod client;
pub mod embedded;
pub mod error;
pub mod eta;
pub mod figures;
pub mod local;
pub mod losses;
pub mod output;
pub mod progress;
pub mod rate_limit;
pub mod record;
pub mod results;
pub mod study_file;

pub use error::{Error, Result};
