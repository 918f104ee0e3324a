//! What a request must show before the dashboard reads it: a `Host` it
//! answers to, and, for anything that changes state, that it comes from the
//! dashboard's own pages.
//!
//! A session cookie is sent by the browser whatever page asks, so the
//! cookie alone would let any web site the user visits act for them
//! (cross-site request forgery), and a site whose name resolves to
//! 127.0.0.1 could even read the answers (DNS rebinding). Hence:
//! - the `Host` header must name this listener: a loopback name, the
//!   address it is bound to, or a name the operator configured
//!   (`--http-host`); a rebinding site's name is none of them;
//! - a request that changes state (POST, the code exchange) must be
//!   same-origin: its `Origin` equal to the dashboard's own, or, from a
//!   browser that sends no `Origin` or withholds it (`Origin: null`, what
//!   Chromium sends for a form posted under a `no-referrer` policy),
//!   `Sec-Fetch-Site: same-origin`, which only the browser sets; a request
//!   with neither is refused too, and so is `null` from anywhere else (a
//!   sandboxed frame, a redirect from another site);
//! - any other request a browser marks `Sec-Fetch-Site: cross-site` or
//!   `same-site` is refused unless it is a top-level navigation (a link
//!   from elsewhere lands on a page, which has no session there, as the
//!   cookie is SameSite=Strict, and shows the login form).

use std::net::{IpAddr, SocketAddr};

use hyper::header::{HOST, HeaderMap, HeaderValue, ORIGIN};

/// The names a listener answers to.
#[derive(Clone, Debug)]
pub struct Names {
    /// Lower-case host names (without port) the `Host` header may carry.
    hosts: Vec<String>,
    scheme: &'static str,
}

/// Why a request was refused before it was read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// 421: the `Host` header names another server (or is missing).
    Host(String),
    /// 403: a cross-site request.
    CrossSite(String),
}

impl Names {
    /// The names of a listener bound to `addr`, with `configured` ones
    /// (host names, or `host:port`; the port is not compared).
    pub fn new(addr: SocketAddr, configured: &[String], tls: bool) -> Names {
        let mut hosts: Vec<String> = ["localhost", "127.0.0.1", "::1"].map(String::from).to_vec();
        if !addr.ip().is_unspecified() {
            hosts.push(addr.ip().to_string());
        }
        hosts.extend(configured.iter().map(|h| host_part(h).to_ascii_lowercase()));
        hosts.dedup();
        Names { hosts, scheme: if tls { "https" } else { "http" } }
    }

    pub fn scheme(&self) -> &'static str {
        self.scheme
    }

    /// Checks the `Host` header; returns it (the dashboard's own origin is `scheme://` and it).
    pub fn host<'a>(&self, headers: &'a HeaderMap) -> Result<&'a str, Refusal> {
        let host = headers.get(HOST).and_then(|h| h.to_str().ok()).unwrap_or("");
        if host.is_empty() {
            return Err(Refusal::Host("the request has no Host header".into()));
        }
        let name = host_part(host).to_ascii_lowercase();
        if !self.hosts.contains(&name) {
            return Err(Refusal::Host(format!(
                "this dashboard does not answer to the host {host:?} (an operator adds a name with --http-host)"
            )));
        }
        Ok(host)
    }

    /// Checks that a state-changing request comes from the dashboard's own origin.
    pub fn same_origin(&self, headers: &HeaderMap, host: &str) -> Result<(), Refusal> {
        let own = format!("{}://{host}", self.scheme);
        match (text(headers.get(ORIGIN)), text(headers.get("sec-fetch-site"))) {
            (Some(origin), _) if origin.eq_ignore_ascii_case(&own) => Ok(()),
            // The browser withheld the origin but says it is this one.
            (Some("null"), Some("same-origin")) => Ok(()),
            (Some(origin), _) => {
                Err(Refusal::CrossSite(format!("refused: the request comes from {origin}, not from this dashboard")))
            }
            (None, Some("same-origin")) => Ok(()),
            _ => Err(Refusal::CrossSite(
                "refused: a request that changes something must come from the dashboard's own pages (no Origin)".into(),
            )),
        }
    }

    /// Checks a request that changes nothing: refused if a browser says
    /// another site sent it, unless it is a top-level navigation.
    pub fn not_cross_site(&self, headers: &HeaderMap) -> Result<(), Refusal> {
        let site = text(headers.get("sec-fetch-site"));
        let navigation = text(headers.get("sec-fetch-mode")) == Some("navigate");
        match site {
            Some("cross-site" | "same-site") if !navigation => {
                Err(Refusal::CrossSite("refused: another site sent this request".into()))
            }
            _ => Ok(()),
        }
    }

    /// Checks the one-time code's exchange: it opens a session, so only a
    /// link opened directly (`Sec-Fetch-Site: none`, as from a terminal) or
    /// from the dashboard itself may do it, never one followed from
    /// another site (which could log the user in as someone else).
    pub fn direct(&self, headers: &HeaderMap) -> Result<(), Refusal> {
        match text(headers.get("sec-fetch-site")) {
            None | Some("none" | "same-origin") => Ok(()),
            Some(site) => Err(Refusal::CrossSite(format!(
                "refused: a login link works only when opened directly, not from another page (Sec-Fetch-Site: \
                 {site})"
            ))),
        }
    }
}

fn text(value: Option<&HeaderValue>) -> Option<&str> {
    value.and_then(|v| v.to_str().ok())
}

/// `host` of `host:port`, `[::1]` and `[::1]:port` as `::1`.
fn host_part(authority: &str) -> &str {
    if let Some(rest) = authority.strip_prefix('[') {
        return rest.split(']').next().unwrap_or("");
    }
    if authority.parse::<IpAddr>().is_ok() {
        return authority;
    }
    authority.rsplit_once(':').map_or(authority, |(host, _)| host)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn headers(pairs: &[(&'static str, &str)]) -> HeaderMap {
        let mut map = HeaderMap::new();
        for (name, value) in pairs {
            map.insert(*name, value.parse().unwrap());
        }
        map
    }

    fn names() -> Names {
        Names::new("127.0.0.1:8780".parse().unwrap(), &["Rmuq.Lab:443".into()], false)
    }

    #[test]
    fn hosts_are_loopback_names_the_bound_address_and_the_configured_ones() {
        let n = names();
        for host in ["localhost:8780", "127.0.0.1:8780", "[::1]:8780", "rmuq.lab", "RMUQ.LAB:8443", "127.0.0.1"] {
            assert!(n.host(&headers(&[("host", host)])).is_ok(), "{host}");
        }
        for host in ["evil.example:8780", "127.0.0.1.evil.example", "", "[::2]:8780"] {
            assert!(matches!(n.host(&headers(&[("host", host)])), Err(Refusal::Host(_))), "{host}");
        }
        assert!(n.host(&HeaderMap::new()).is_err());
        let any = Names::new("0.0.0.0:80".parse().unwrap(), &[], true);
        assert!(any.host(&headers(&[("host", "0.0.0.0")])).is_err(), "the unspecified address names nothing");
        assert_eq!(any.scheme(), "https");
    }

    #[test]
    fn changes_need_the_dashboards_own_origin() {
        let n = names();
        let host = "127.0.0.1:8780";
        assert!(n.same_origin(&headers(&[("origin", "http://127.0.0.1:8780")]), host).is_ok());
        assert!(n.same_origin(&headers(&[("sec-fetch-site", "same-origin")]), host).is_ok());
        let withheld = headers(&[("origin", "null"), ("sec-fetch-site", "same-origin")]);
        assert!(n.same_origin(&withheld, host).is_ok(), "a form posted by a page whose policy hides its origin");
        for refused in [
            headers(&[("origin", "http://127.0.0.1:9999")]),
            headers(&[("origin", "https://127.0.0.1:8780")]),
            headers(&[("origin", "null")]),
            headers(&[("origin", "null"), ("sec-fetch-site", "cross-site")]),
            headers(&[("origin", "null"), ("sec-fetch-site", "same-site")]),
            headers(&[("origin", "http://evil.example"), ("sec-fetch-site", "same-origin")]),
            headers(&[("sec-fetch-site", "same-site")]),
            headers(&[("sec-fetch-site", "none")]),
            HeaderMap::new(),
        ] {
            assert!(matches!(n.same_origin(&refused, host), Err(Refusal::CrossSite(_))), "{refused:?}");
        }
    }

    #[test]
    fn reads_from_other_sites_are_refused_but_navigations_land() {
        let n = names();
        assert!(n.not_cross_site(&HeaderMap::new()).is_ok());
        assert!(n.not_cross_site(&headers(&[("sec-fetch-site", "same-origin")])).is_ok());
        assert!(n.not_cross_site(&headers(&[("sec-fetch-site", "cross-site")])).is_err());
        assert!(n.not_cross_site(&headers(&[("sec-fetch-site", "same-site"), ("sec-fetch-mode", "cors")])).is_err());
        let link = headers(&[("sec-fetch-site", "cross-site"), ("sec-fetch-mode", "navigate")]);
        assert!(n.not_cross_site(&link).is_ok());
        assert!(n.direct(&link).is_err(), "a login link followed from another site");
        assert!(n.direct(&headers(&[("sec-fetch-site", "none")])).is_ok());
        assert!(n.direct(&HeaderMap::new()).is_ok());
    }
}
