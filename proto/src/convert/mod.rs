//! The one conversion between the core's types and the wire messages.
//!
//! The CLI reads a TOML study, sends it as a message, and the server turns it
//! back into the core's [`rmuq::Study`] before validating it: if the two
//! forms could drift, a study would mean one thing locally and another on the
//! server. So every mapping lives here, each direction next to the other, and
//! the tests check the round trips.
//!
//! Studies convert without loss both ways (a message section that is absent
//! is an empty section; an unset `Numbers` or `Sigma` inside a message is
//! "not given" where the field is optional, and an empty list inside a map,
//! which validation then refuses by name). Statistics convert without loss
//! from the core to the wire; the way back checks the shape (six metrics,
//! known series) and says where it is wrong. Per-sample traces are not part
//! of the API: they stay in the process that asked for them.
//!
//! One file per message family: [`study`] (the study and its sections),
//! [`window`] (statistics and parts' windows), [`summary`] (the end-of-study
//! summary and what a precision check found), and here the designs and the
//! refused fields.

use rmuq::{Design, FieldError, InvalidStudy};
use tonic_types::{BadRequest, FieldViolation};

use crate::v1;

mod study;
mod summary;
mod window;

pub use summary::{precision_check_from_pb, precision_check_to_pb, series_precision_from_pb, series_precision_to_pb};
pub use window::part_window_from_pb;

/// A message that does not have the shape of the core type it stands for.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ConvertError {
    /// Dotted path of the offending field in the message.
    pub field: String,
    pub message: String,
}

impl ConvertError {
    fn new(field: impl Into<String>, message: impl Into<String>) -> ConvertError {
        ConvertError { field: field.into(), message: message.into() }
    }
}

// ---------------------------------------------------------------- designs

/// A design's overrides, each value as its JSON text.
impl From<&Design> for v1::Design {
    fn from(d: &Design) -> v1::Design {
        let overrides =
            d.overrides.iter().map(|(field, value)| v1::Override { field: field.clone(), value: value.to_string() });
        v1::Design { overrides: overrides.collect() }
    }
}

/// The designs of a batch; a value that is not JSON is refused as
/// `designs[k].field` (by the core's [`rmuq::design::parse`]).
pub fn designs_from_pb(designs: Vec<v1::Design>) -> Result<Vec<Design>, InvalidStudy> {
    rmuq::design::parse(designs.into_iter().map(|d| d.overrides.into_iter().map(|o| (o.field, o.value)).collect()))
}

// ----------------------------------------------------------------- errors

/// One field violation per refused field, named as in the study file.
pub fn bad_request(invalid: &InvalidStudy) -> BadRequest {
    BadRequest::new(
        invalid.0.iter().map(|e| FieldViolation::new(e.field.clone(), e.message.clone())).collect::<Vec<_>>(),
    )
}

/// The refused fields a `BadRequest` names (the client's side of [`bad_request`]).
pub fn field_errors(bad: &BadRequest) -> InvalidStudy {
    InvalidStudy(
        bad.field_violations
            .iter()
            .map(|v| FieldError { field: v.field.clone(), message: v.description.clone() })
            .collect(),
    )
}

#[cfg(test)]
mod tests;
