//! Every address the dashboard answers, and the order of the checks in
//! front of them: the `Host` and cross-site rules ([`super::guard`]) for
//! every request; then the login page, its stylesheet and the sign-in
//! exchanges, the only things served without a session; then the session,
//! and the views and data of the caller it names.

use std::collections::HashMap;
use std::convert::Infallible;
use std::sync::Arc;

use hyper::body::Incoming;
use hyper::{Method, Request, StatusCode};

use super::form::query;
use super::reply::{self, Reply};
use super::session::Who;
use super::{Dashboard, api, assets, download, login, sse};
use crate::store::StudyId;

pub async fn handle(dashboard: Arc<Dashboard>, request: Request<Incoming>) -> Result<Reply, Infallible> {
    Ok(route(&dashboard, request).await)
}

async fn route(dashboard: &Dashboard, request: Request<Incoming>) -> Reply {
    let headers = request.headers();
    let host = match dashboard.names.host(headers) {
        Ok(host) => host.to_owned(),
        Err(r) => return reply::refusal(r),
    };
    let reads = matches!(*request.method(), Method::GET | Method::HEAD);
    let checked =
        if reads { dashboard.names.not_cross_site(headers) } else { dashboard.names.same_origin(headers, &host) };
    if let Err(r) = checked {
        return reply::refusal(r);
    }
    let path = request.uri().path().to_owned();
    let query = query(request.uri().query().unwrap_or(""));
    let method = request.method().clone();
    match (&method, path.as_str()) {
        (&Method::GET, "/login") => {
            return match query.get("code") {
                Some(code) => login::exchange(dashboard, request.headers(), code),
                None => login::page(StatusCode::OK, ""),
            };
        }
        (&Method::POST, "/login") => return login::with_token(dashboard, request).await,
        (&Method::GET, p) => {
            if let Some(asset) = assets::find(p).filter(|a| a.public) {
                return reply::with(StatusCode::OK, asset.content_type, asset.body);
            }
        }
        _ => {}
    }
    let Some(who) = login::viewer(dashboard, request.headers()).await else {
        return if path.starts_with("/api/") {
            reply::refused_with(StatusCode::UNAUTHORIZED, "no session: sign in at /login (`rmuq ui` prints a link)")
        } else {
            reply::redirect("/login")
        };
    };
    if path.starts_with("/api/")
        && let Err(status) = dashboard.rate.admit(&who.caller.owner)
    {
        return reply::refused(&status);
    }
    signed_in(dashboard, &who, request, &method, &path, &query).await
}

async fn signed_in(
    dashboard: &Dashboard,
    who: &Who,
    request: Request<Incoming>,
    method: &Method,
    path: &str,
    query: &HashMap<String, String>,
) -> Reply {
    let segments: Vec<&str> = path.trim_start_matches('/').split('/').collect();
    let caller = &who.caller;
    match (method, segments.as_slice()) {
        (&Method::POST, ["logout"]) => login::logout(dashboard, request.headers()),
        (&Method::GET, [""] | ["studies", _] | ["compare"]) => reply::html(StatusCode::OK, assets::APP),
        (&Method::GET, ["assets", ..]) => match assets::find(path) {
            Some(asset) => reply::with(StatusCode::OK, asset.content_type, asset.body),
            None => reply::text(StatusCode::NOT_FOUND, "no such file"),
        },
        (&Method::GET, ["api", "me"]) => api::me(dashboard, who),
        (&Method::GET, ["api", "studies"]) => api::list(dashboard, caller, query).await,
        (_, ["api", "studies", id, rest @ ..]) => {
            let Some(id) = study_id(id) else {
                return reply::refused_with(StatusCode::BAD_REQUEST, "a study id is a positive integer");
            };
            study(dashboard, who, request, method, id, rest, query).await
        }
        (&Method::GET, _) => reply::text(StatusCode::NOT_FOUND, "no such page"),
        _ => reply::text(StatusCode::METHOD_NOT_ALLOWED, "not allowed here"),
    }
}

async fn study(
    dashboard: &Dashboard,
    who: &Who,
    request: Request<Incoming>,
    method: &Method,
    id: StudyId,
    rest: &[&str],
    query: &HashMap<String, String>,
) -> Reply {
    let caller = &who.caller;
    match (method, rest) {
        (&Method::GET, []) => api::detail(dashboard, caller, id).await,
        (&Method::GET, ["stats"]) => api::stats(dashboard, caller, id, query).await,
        (&Method::GET, ["events"]) => sse::events(dashboard, caller, id, query, request.headers()).await,
        (&Method::GET, ["stats.csv"]) => download::stats_csv(dashboard, caller, id).await,
        (&Method::GET, ["schedule.csv"]) => download::schedule_csv(dashboard, caller, id).await,
        (&Method::GET, ["summary.json"]) => download::summary_json(dashboard, caller, id).await,
        (&Method::POST, ["cancel"]) => api::cancel(dashboard, caller, id).await,
        (&Method::POST, ["delete"]) => api::delete(dashboard, caller, id).await,
        (&Method::GET, _) => reply::refused_with(StatusCode::NOT_FOUND, "no such address"),
        _ => reply::refused_with(StatusCode::METHOD_NOT_ALLOWED, "not allowed here"),
    }
}

fn study_id(text: &str) -> Option<StudyId> {
    text.parse::<StudyId>().ok().filter(|id| *id > 0 && text.bytes().all(|b| b.is_ascii_digit()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dashboard::form::form_value;

    #[test]
    fn queries_and_forms_decode() {
        let q = query("metric=e_x&points=500&name=a+b%2Fc&empty=&bad=%zz&tail=%4");
        assert_eq!(q["metric"], "e_x");
        assert_eq!(q["name"], "a b/c");
        assert_eq!(q["empty"], "");
        assert_eq!(q["bad"], "%zz");
        assert_eq!(q["tail"], "%4");
        assert_eq!(form_value("token=rmuq_ab%31", "token").as_deref(), Some("rmuq_ab1"));
        assert_eq!(study_id("12"), Some(12));
        for bad in ["0", "-1", "+1", "1x", ""] {
            assert_eq!(study_id(bad), None, "{bad}");
        }
    }
}
