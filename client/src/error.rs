//! The one error type of the command line, printed as a single line.
//!
//! Every failure a user can cause (a bad study file, an unreachable server,
//! a study the server refuses) ends the program with one line that names
//! what is wrong, and an exit code that scripts can tell apart.

use std::fmt;
use std::path::Path;

use rmuq::InvalidStudy;

/// Exit codes, documented in `docs/cli.md`.
pub mod exit {
    /// Any other failure (files, figures, a study that failed on the server).
    pub const FAILURE: i32 = 1;
    /// The study file or a command-line value is refused.
    pub const INVALID: i32 = 2;
    /// No server answers at the given address.
    pub const UNREACHABLE: i32 = 3;
    /// The server refused the request (not found, wrong state, limits).
    pub const REFUSED: i32 = 4;
    /// The study was cancelled while it was watched.
    pub const CANCELLED: i32 = 5;
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The study file cannot be read or parsed, or does not validate.
    #[error("{0}")]
    Invalid(String),
    #[error("{0}")]
    Unreachable(String),
    #[error("{0}")]
    Refused(String),
    #[error("{0}")]
    Cancelled(String),
    #[error("{0}")]
    Failure(String),
}

impl Error {
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Invalid(_) => exit::INVALID,
            Error::Unreachable(_) => exit::UNREACHABLE,
            Error::Refused(_) => exit::REFUSED,
            Error::Cancelled(_) => exit::CANCELLED,
            Error::Failure(_) => exit::FAILURE,
        }
    }

    /// A file that cannot be read or written, with its path.
    pub fn io(path: &Path, action: &str, e: impl fmt::Display) -> Error {
        Error::Failure(format!("cannot {action} {}: {e}", path.display()))
    }

    /// Validation refusals of a study, on one line.
    pub fn invalid_study(origin: &str, e: &InvalidStudy) -> Error {
        let fields: Vec<String> = e.0.iter().map(|f| f.to_string()).collect();
        Error::Invalid(format!("{origin}: invalid study: {}", fields.join("; ")))
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
