//! Building the dashboard's responses, each with the headers every answer
//! carries: a content security policy that runs only the dashboard's own
//! scripts (so that a study's name, shown on a page, can never run as
//! script), no framing (no clickjacking of the cancel button), a referrer
//! for the dashboard's own requests only (`same-origin`: a login link's
//! code never leaves in a `Referer`, and the browser still sends the real
//! `Origin` with a form the dashboard posts to itself, which the guard
//! checks), and no caching (the pages show live state, and an answer for
//! one owner must not be kept).

use std::convert::Infallible;

use http_body_util::combinators::BoxBody;
use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper::header::{self, HeaderValue};
use hyper::{Response, StatusCode};
use rmuq_proto::error;
use serde::Serialize;
use tonic::Code;

use super::guard::Refusal;

/// Why a streamed body stopped early: hyper then cuts the connection, so a
/// download that failed half way never looks complete.
pub type BodyError = Box<dyn std::error::Error + Send + Sync>;
pub type Body = BoxBody<Bytes, BodyError>;
pub type Reply = Response<Body>;

const POLICY: &str = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; \
                      connect-src 'self'; form-action 'self'; frame-ancestors 'none'; base-uri 'none'";

/// Under `no-referrer` Chromium sends `Origin: null` with a form POST, even
/// to the page's own origin; `same-origin` keeps the referrer (and its
/// query, a login code) within the dashboard and the `Origin` real.
pub const REFERRER_POLICY: &str = "same-origin";

/// A body of `bytes`, whole.
pub fn full(bytes: impl Into<Bytes>) -> Body {
    Full::new(bytes.into()).map_err(|never: Infallible| match never {}).boxed()
}

/// A response of `status` with `body` of `content_type` and the common headers.
pub fn with(status: StatusCode, content_type: &str, body: impl Into<Bytes>) -> Reply {
    let mut response = Response::new(full(body));
    *response.status_mut() = status;
    set(&mut response, header::CONTENT_TYPE, content_type);
    secure(response)
}

/// Adds the headers every answer carries.
pub fn secure(mut response: Reply) -> Reply {
    set(&mut response, header::CONTENT_SECURITY_POLICY, POLICY);
    set(&mut response, header::X_CONTENT_TYPE_OPTIONS, "nosniff");
    set(&mut response, header::X_FRAME_OPTIONS, "DENY");
    set(&mut response, header::REFERRER_POLICY, REFERRER_POLICY);
    set(&mut response, header::CACHE_CONTROL, "no-store");
    response
}

pub fn set(response: &mut Reply, name: header::HeaderName, value: &str) {
    if let Ok(value) = HeaderValue::from_str(value) {
        response.headers_mut().insert(name, value);
    }
}

pub fn html(status: StatusCode, body: impl Into<Bytes>) -> Reply {
    with(status, "text/html; charset=utf-8", body)
}

pub fn text(status: StatusCode, message: impl Into<String>) -> Reply {
    let mut message = message.into();
    message.push('\n');
    with(status, "text/plain; charset=utf-8", message)
}

pub fn json(status: StatusCode, value: &impl Serialize) -> Reply {
    match serde_json::to_vec(value) {
        Ok(body) => with(status, "application/json", body),
        Err(e) => text(StatusCode::INTERNAL_SERVER_ERROR, format!("cannot encode the answer: {e}")),
    }
}

/// `303 See Other` to `location`.
pub fn redirect(location: &str) -> Reply {
    let mut response = with(StatusCode::SEE_OTHER, "text/plain; charset=utf-8", "");
    set(&mut response, header::LOCATION, location);
    response
}

/// A file to save, named `name`.
pub fn download(content_type: &str, name: &str, body: Body) -> Reply {
    let mut response = Response::new(body);
    set(&mut response, header::CONTENT_TYPE, content_type);
    set(&mut response, header::CONTENT_DISPOSITION, &format!("attachment; filename=\"{name}\""));
    secure(response)
}

#[derive(Serialize)]
struct Refused<'a> {
    error: &'a str,
    reason: Option<String>,
}

/// A refusal of the shared rules (a gRPC status) as JSON with its HTTP status.
pub fn refused(status: &tonic::Status) -> Reply {
    let code = match status.code() {
        Code::InvalidArgument | Code::OutOfRange => StatusCode::BAD_REQUEST,
        Code::Unauthenticated => StatusCode::UNAUTHORIZED,
        Code::PermissionDenied => StatusCode::FORBIDDEN,
        Code::NotFound => StatusCode::NOT_FOUND,
        Code::AlreadyExists | Code::FailedPrecondition | Code::Aborted => StatusCode::CONFLICT,
        Code::ResourceExhausted => StatusCode::TOO_MANY_REQUESTS,
        Code::Unavailable => StatusCode::SERVICE_UNAVAILABLE,
        Code::DeadlineExceeded => StatusCode::GATEWAY_TIMEOUT,
        _ => StatusCode::INTERNAL_SERVER_ERROR,
    };
    json(code, &Refused { error: status.message(), reason: error::reason_of(status) })
}

/// A JSON refusal of the dashboard's own (no gRPC status behind it).
pub fn refused_with(code: StatusCode, message: &str) -> Reply {
    json(code, &Refused { error: message, reason: None })
}

/// A refusal of the guard, as an answer.
pub fn refusal(refusal: Refusal) -> Reply {
    match refusal {
        Refusal::Host(message) => text(StatusCode::MISDIRECTED_REQUEST, message),
        Refusal::CrossSite(message) => text(StatusCode::FORBIDDEN, message),
    }
}
