//! Signing in and out: the one-time link's exchange, the token form, the
//! session cookie, and finding the session of a request.
//!
//! The cookie is `HttpOnly` (no script reads it, so an injected script
//! could not carry it away), `SameSite=Strict` (no other site's page makes
//! the browser send it), `Path=/`, `Secure` when the dashboard speaks TLS,
//! and lasts as long as the session ([`SESSION_TTL`]).

use http_body_util::{BodyExt, Limited};
use hyper::body::Incoming;
use hyper::header::{COOKIE, HeaderMap, SET_COOKIE};
use hyper::{Request, StatusCode};

use super::reply::{self, Reply};
use super::session::{SESSION_TTL, Who};
use super::{Dashboard, assets};
use crate::identity::{self, Proof};

/// The session cookie's name.
pub const COOKIE_NAME: &str = "rmuq_session";
/// The largest login form read.
const MAX_FORM_BYTES: usize = 4 << 10;

/// The session id a request's cookie carries.
pub fn session_id(headers: &HeaderMap) -> Option<&str> {
    headers
        .get_all(COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .find_map(|pair| pair.trim().strip_prefix(COOKIE_NAME)?.strip_prefix('='))
        .filter(|id| !id.is_empty())
}

/// The signed-in caller of a request, as of now: a token's session ends
/// when the token is revoked, as its gRPC calls would be refused.
pub async fn viewer(dashboard: &Dashboard, headers: &HeaderMap) -> Option<Who> {
    let id = session_id(headers)?;
    let who = dashboard.sessions.get(id)?;
    match who.proof {
        Proof::Peer => Some(who),
        Proof::Token(hash) => match identity::token_hash_caller(dashboard.store.as_ref(), &hash).await {
            Ok(caller) => Some(Who { caller, proof: who.proof }),
            Err(_) => {
                dashboard.sessions.close(id);
                None
            }
        },
    }
}

fn cookie(dashboard: &Dashboard, value: &str, max_age: u64) -> String {
    let secure = if dashboard.names.scheme() == "https" { "; Secure" } else { "" };
    format!("{COOKIE_NAME}={value}; HttpOnly; SameSite=Strict; Path=/; Max-Age={max_age}{secure}")
}

/// Opens a session for `who` and sends the browser to the queue.
fn signed_in(dashboard: &Dashboard, who: Who) -> Reply {
    tracing::info!(owner = %who.caller.owner, "dashboard: signed in");
    match dashboard.sessions.open(who) {
        Ok(id) => {
            let mut response = reply::redirect("/");
            reply::set(&mut response, SET_COOKIE, &cookie(dashboard, &id, SESSION_TTL.as_secs()));
            response
        }
        Err(status) => page(StatusCode::SERVICE_UNAVAILABLE, status.message()),
    }
}

/// The login page with `message`.
pub fn page(status: StatusCode, message: &str) -> Reply {
    reply::html(status, assets::login_page(message))
}

/// `GET /login?code=CODE`: a one-time link from `rmuq ui`.
pub fn exchange(dashboard: &Dashboard, headers: &HeaderMap, code: &str) -> Reply {
    if let Err(refusal) = dashboard.names.direct(headers) {
        return reply::refusal(refusal);
    }
    match dashboard.sessions.redeem_code(code) {
        Some(who) => signed_in(dashboard, who),
        None => page(
            StatusCode::UNAUTHORIZED,
            "This login link has expired or was used already: run `rmuq ui` again, or sign in with a token.",
        ),
    }
}

/// `POST /login` with `token=...`: the token form of remote users.
pub async fn with_token(dashboard: &Dashboard, request: Request<Incoming>) -> Reply {
    let body = match Limited::new(request.into_body(), MAX_FORM_BYTES).collect().await {
        Ok(body) => body.to_bytes(),
        Err(_) => return page(StatusCode::PAYLOAD_TOO_LARGE, "The form is too large."),
    };
    let form = String::from_utf8_lossy(&body);
    let token = super::form::form_value(&form, "token").unwrap_or_default();
    match identity::token_caller(dashboard.store.as_ref(), token.trim()).await {
        Ok(caller) => {
            let proof = Proof::Token(crate::token::hash(token.trim()));
            signed_in(dashboard, Who { caller, proof })
        }
        Err(status) => page(StatusCode::UNAUTHORIZED, status.message()),
    }
}

/// `POST /logout`.
pub fn logout(dashboard: &Dashboard, headers: &HeaderMap) -> Reply {
    if let Some(id) = session_id(headers) {
        dashboard.sessions.close(id);
    }
    let mut response = reply::redirect("/login");
    reply::set(&mut response, SET_COOKIE, &cookie(dashboard, "", 0));
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_session_cookie_is_found_among_others() {
        let mut headers = HeaderMap::new();
        headers.append(COOKIE, "theme=dark; rmuq_session=abc123; x=y".parse().unwrap());
        assert_eq!(session_id(&headers), Some("abc123"));
        let mut other = HeaderMap::new();
        other.append(COOKIE, "rmuq_sessionx=1; rmuq_session=".parse().unwrap());
        assert_eq!(session_id(&other), None);
        assert_eq!(session_id(&HeaderMap::new()), None);
    }
}
