//! The error model shared by the server and its clients (AIP-193).
//!
//! Every refusal is a gRPC status whose details hold a `google.rpc.Status`
//! with an `ErrorInfo` (domain [`DOMAIN`], a machine-readable reason from
//! [`reason`]) and, for bad input, a `BadRequest` naming each field. A
//! study that fails after it was accepted carries the same `google.rpc.Status`
//! in its record and as the last event of its watch stream, so a client
//! handles both the same way: [`to_rpc`] and [`from_rpc`] move between the
//! two forms without losing the details.

use std::collections::HashMap;

use prost::Message;
use tonic::Code;
use tonic_types::{ErrorDetails, FieldViolation, StatusExt};

use crate::convert;

/// `ErrorInfo.domain` of every rmuq error.
pub const DOMAIN: &str = "rmuq.v1";

/// `ErrorInfo.reason` values (documented with their codes in `studies.proto`).
pub mod reason {
    pub const INVALID_STUDY: &str = "INVALID_STUDY";
    pub const INVALID_REQUEST: &str = "INVALID_REQUEST";
    pub const REQUEST_ID_REUSED: &str = "REQUEST_ID_REUSED";
    pub const QUEUE_FULL: &str = "QUEUE_FULL";
    pub const TOO_MANY_WATCHERS: &str = "TOO_MANY_WATCHERS";
    pub const STUDY_NOT_FOUND: &str = "STUDY_NOT_FOUND";
    pub const STUDY_FINISHED: &str = "STUDY_FINISHED";
    pub const STUDY_NOT_FINISHED: &str = "STUDY_NOT_FINISHED";
    pub const CANCELLED: &str = "CANCELLED";
    pub const SHUTTING_DOWN: &str = "SHUTTING_DOWN";
    pub const STORE_FAILED: &str = "STORE_FAILED";
    pub const ENGINE_FAILED: &str = "ENGINE_FAILED";
    /// UNAUTHENTICATED: a TCP request without a valid bearer token.
    pub const TOKEN_REQUIRED: &str = "TOKEN_REQUIRED";
    /// UNAUTHENTICATED: the token is malformed, unknown or revoked.
    pub const TOKEN_INVALID: &str = "TOKEN_INVALID";
    /// PERMISSION_DENIED: the caller may not do this to this study.
    pub const NOT_OWNER: &str = "NOT_OWNER";
    /// PERMISSION_DENIED: `x-rmuq-owner` names someone other than the caller.
    pub const OWNER_MISMATCH: &str = "OWNER_MISMATCH";
    /// PERMISSION_DENIED: a priority above the owner's ceiling.
    pub const PRIORITY_RESERVED: &str = "PRIORITY_RESERVED";
    /// RESOURCE_EXHAUSTED: a per-owner limit (named in the message) is reached.
    pub const OWNER_LIMIT: &str = "OWNER_LIMIT";
    /// RESOURCE_EXHAUSTED: the owner sends requests faster than the rate limit.
    pub const RATE_LIMITED: &str = "RATE_LIMITED";
    /// FAILED_PRECONDITION: a login link asked of a server without a dashboard.
    pub const NO_DASHBOARD: &str = "NO_DASHBOARD";
}

/// A status with an `ErrorInfo` of `reason`.
pub fn status(code: Code, reason: &str, message: impl Into<String>) -> tonic::Status {
    let details = ErrorDetails::with_error_info(reason, DOMAIN, HashMap::new());
    tonic::Status::with_error_details(code, message, details)
}

/// `INVALID_ARGUMENT` for a study that breaks rules: one field violation per
/// refused field, named as in the study file.
pub fn invalid_study(invalid: &rmuq::InvalidStudy) -> tonic::Status {
    let mut details = ErrorDetails::with_error_info(reason::INVALID_STUDY, DOMAIN, HashMap::new());
    details.set_bad_request(convert::bad_request(invalid).field_violations);
    tonic::Status::with_error_details(Code::InvalidArgument, invalid.to_string(), details)
}

/// `INVALID_ARGUMENT` for a malformed request field (not the study).
pub fn invalid_request(field: &str, message: impl Into<String>) -> tonic::Status {
    let message = message.into();
    let mut details = ErrorDetails::with_error_info(reason::INVALID_REQUEST, DOMAIN, HashMap::new());
    details.set_bad_request(vec![FieldViolation::new(field, message.clone())]);
    tonic::Status::with_error_details(Code::InvalidArgument, format!("{field}: {message}"), details)
}

/// The `google.rpc.Status` a gRPC status stands for, details included.
pub fn to_rpc(status: &tonic::Status) -> tonic_types::pb::Status {
    match tonic_types::pb::Status::decode(status.details()) {
        Ok(rpc) if !status.details().is_empty() => rpc,
        _ => tonic_types::pb::Status { code: status.code() as i32, message: status.message().into(), details: vec![] },
    }
}

/// The gRPC status for a `google.rpc.Status` (from a record or a stream), so
/// that `tonic_types::StatusExt` reads its details.
pub fn from_rpc(rpc: &tonic_types::pb::Status) -> tonic::Status {
    tonic::Status::with_details(Code::from_i32(rpc.code), rpc.message.clone(), rpc.encode_to_vec().into())
}

/// The `ErrorInfo.reason` of an rmuq error, if it has one.
pub fn reason_of(status: &tonic::Status) -> Option<String> {
    status.get_details_error_info().filter(|info| info.domain == DOMAIN).map(|info| info.reason)
}

/// The delay a refusal asks its client to wait before it sends the request
/// again (its `google.rpc.RetryInfo`), if it carries one.
pub fn retry_delay(status: &tonic::Status) -> Option<std::time::Duration> {
    status.get_details_retry_info().and_then(|info| info.retry_delay)
}

/// The refused fields of an `INVALID_ARGUMENT` status (empty if none).
pub fn field_errors(status: &tonic::Status) -> Vec<rmuq::FieldError> {
    status.get_details_bad_request().map(|b| convert::field_errors(&b).0).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_study_carries_reason_and_fields() {
        let invalid = rmuq::InvalidStudy(vec![
            rmuq::FieldError { field: "task.dt".into(), message: "must be > 0 s (got 0)".into() },
            rmuq::FieldError { field: "samples".into(), message: "must be between 1 and 10 (got 11)".into() },
        ]);
        let status = invalid_study(&invalid);
        assert_eq!(status.code(), Code::InvalidArgument);
        assert_eq!(reason_of(&status).as_deref(), Some(reason::INVALID_STUDY));
        assert_eq!(field_errors(&status), invalid.0);
    }

    #[test]
    fn rpc_status_round_trip_keeps_details() {
        let status = status(Code::ResourceExhausted, reason::QUEUE_FULL, "too many queued");
        let rpc = to_rpc(&status);
        assert_eq!(rpc.code, Code::ResourceExhausted as i32);
        assert_eq!(rpc.message, "too many queued");
        let back = from_rpc(&rpc);
        assert_eq!(back.code(), Code::ResourceExhausted);
        assert_eq!(reason_of(&back).as_deref(), Some(reason::QUEUE_FULL));
    }

    #[test]
    fn plain_status_becomes_rpc_status_without_details() {
        let rpc = to_rpc(&tonic::Status::unavailable("gone"));
        assert_eq!((rpc.code, rpc.message.as_str(), rpc.details.len()), (Code::Unavailable as i32, "gone", 0));
    }
}
