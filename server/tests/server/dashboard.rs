//! The dashboard's HTTP rules, against a real server on port 0: the login
//! link's exchange for a cookie (once, with the cookie's flags), the token
//! form and revocation, the `Host` and cross-site refusals, that nothing
//! but the login page is served without a session, the same visibility
//! and owner rules as gRPC, and that the columns, the live events and the
//! downloads hold the engine's numbers.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use rmuq_proto::error::{self, reason};
use rmuq_proto::v1;
use rmuq_server::identity::Visibility;
use serde_json::Value;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tonic::Code;

use crate::support::*;

/// One HTTP/1.1 answer.
#[derive(Debug)]
struct Answer {
    status: u16,
    headers: Vec<(String, String)>,
    body: String,
}

impl Answer {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(n, _)| n.eq_ignore_ascii_case(name)).map(|(_, v)| v.as_str())
    }

    fn json(&self) -> Value {
        serde_json::from_str(&self.body).unwrap_or_else(|e| panic!("{e}: {}", self.body))
    }
}

/// Decodes a chunked body.
fn unchunk(mut raw: &str) -> String {
    let mut out = String::new();
    loop {
        let (size, rest) = raw.split_once("\r\n").expect("a chunk size line");
        let size = usize::from_str_radix(size.trim(), 16).expect("a hex chunk size");
        if size == 0 {
            return out;
        }
        out.push_str(&rest[..size]);
        raw = &rest[size + 2..];
    }
}

fn parse(raw: &str) -> Answer {
    let (head, body) = raw.split_once("\r\n\r\n").expect("a header block");
    let mut lines = head.lines();
    let status = lines.next().unwrap().split_whitespace().nth(1).unwrap().parse().unwrap();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let chunked = headers.iter().any(|(n, v)| n == "transfer-encoding" && v.contains("chunked"));
    let body = if chunked { unchunk(body) } else { body.to_string() };
    Answer { status, headers, body }
}

/// The dashboard of a test server, spoken to as a browser would.
struct Browser {
    addr: SocketAddr,
    cookie: Option<String>,
}

impl Browser {
    fn of(server: &TestServer) -> Browser {
        Browser { addr: server.handle.dashboard_addr().expect("the dashboard is served"), cookie: None }
    }

    fn host(&self) -> String {
        self.addr.to_string()
    }

    fn origin(&self) -> String {
        format!("http://{}", self.addr)
    }

    async fn send(&self, method: &str, path: &str, headers: &[(&str, String)], body: &str) -> Answer {
        let mut stream = TcpStream::connect(self.addr).await.unwrap();
        let mut request = format!("{method} {path} HTTP/1.1\r\nConnection: close\r\n");
        let has_host = headers.iter().any(|(n, _)| n.eq_ignore_ascii_case("host"));
        if !has_host {
            request.push_str(&format!("Host: {}\r\n", self.host()));
        }
        if let Some(cookie) = &self.cookie {
            request.push_str(&format!("Cookie: {cookie}\r\n"));
        }
        for (name, value) in headers {
            request.push_str(&format!("{name}: {value}\r\n"));
        }
        request.push_str(&format!("Content-Length: {}\r\n\r\n{body}", body.len()));
        stream.write_all(request.as_bytes()).await.unwrap();
        let mut raw = Vec::new();
        tokio::time::timeout(Duration::from_secs(30), stream.read_to_end(&mut raw)).await.unwrap().unwrap();
        parse(&String::from_utf8_lossy(&raw))
    }

    async fn get(&self, path: &str) -> Answer {
        self.send("GET", path, &[], "").await
    }

    /// A POST from the dashboard's own page.
    async fn post(&self, path: &str) -> Answer {
        self.send("POST", path, &[("Origin", self.origin())], "").await
    }

    /// Follows a login link as a browser opened from a terminal does.
    async fn sign_in(&mut self, url: &str) -> Answer {
        let path = &url[url.find("/login?").expect("a login link")..];
        let answer = self.send("GET", path, &[("Sec-Fetch-Site", "none".into())], "").await;
        if let Some(set) = answer.header("set-cookie") {
            self.cookie = Some(set.split(';').next().unwrap().to_string());
        }
        answer
    }
}

async fn login_link(client: &mut Client, owner: &str) -> v1::LoginLink {
    client.create_login_link(from(owner, v1::CreateLoginLinkRequest {})).await.unwrap().into_inner()
}

/// A browser signed in as `owner` through a login link.
async fn signed_in(server: &TestServer, owner: &str) -> Browser {
    let mut client = server.client().await;
    let link = login_link(&mut client, owner).await;
    let mut browser = Browser::of(server);
    assert_eq!(browser.sign_in(&link.url).await.status, 303);
    browser
}

async fn dashboard(configure: impl FnOnce(&mut rmuq_server::Config)) -> TestServer {
    TestServer::start(|config| {
        config.http = Some("127.0.0.1:0".parse().unwrap());
        configure(config);
    })
    .await
}

#[tokio::test]
async fn a_login_link_opens_one_strict_httponly_session_and_nothing_else_is_served_without_one() {
    let server = dashboard(|_| {}).await;
    let mut client = server.client().await;
    let link = login_link(&mut client, "ann").await;
    assert_eq!(link.owner, "ann");
    assert!(link.url.starts_with(&format!("{}/login?code=", server.handle.dashboard_url().unwrap())), "{link:?}");
    let expires = link.expire_time.unwrap().seconds - rmuq_server::record::now() / 1_000_000_000;
    assert!((1..=60).contains(&expires), "the code lasts a minute, not {expires} s");

    let anonymous = Browser::of(&server);
    for page in ["/", "/studies/1", "/compare?ids=1,2", "/assets/app.js", "/assets/uPlot.iife.min.js"] {
        let answer = anonymous.get(page).await;
        assert_eq!((answer.status, answer.header("location")), (303, Some("/login")), "{page}");
    }
    for api in ["/api/me", "/api/studies", "/api/studies/1/stats", "/api/studies/1/stats.csv"] {
        assert_eq!(anonymous.get(api).await.status, 401, "{api}");
    }
    assert_eq!(anonymous.post("/api/studies/1/cancel").await.status, 401);
    let login = anonymous.get("/login").await;
    assert_eq!(login.status, 200);
    assert!(login.body.contains("rmuq ui") && login.body.contains("name=\"token\""), "{}", login.body);
    let policy = login.header("content-security-policy").unwrap();
    assert!(policy.contains("script-src 'self'") && policy.contains("frame-ancestors 'none'"), "{policy}");
    assert_eq!(login.header("referrer-policy"), Some("same-origin"), "no-referrer makes Chromium post Origin: null");
    assert_eq!(anonymous.get("/assets/style.css").await.status, 200, "the login page's stylesheet");

    let mut browser = Browser::of(&server);
    let signed = browser.sign_in(&link.url).await;
    assert_eq!((signed.status, signed.header("location")), (303, Some("/")));
    let cookie = signed.header("set-cookie").unwrap();
    let flags: Vec<&str> = cookie.split(';').map(str::trim).collect();
    assert!(flags[0].starts_with("rmuq_session=") && flags[0].len() > 40, "{cookie}");
    for flag in ["HttpOnly", "SameSite=Strict", "Path=/"] {
        assert!(flags.contains(&flag), "{flag} in {cookie}");
    }
    assert!(flags.iter().any(|f| f.starts_with("Max-Age=")), "{cookie}");
    assert!(!flags.contains(&"Secure"), "plain HTTP on loopback sets no Secure flag");
    let me = browser.get("/api/me").await.json();
    assert_eq!((me["owner"].as_str(), me["admin"].as_bool()), (Some("ann"), Some(false)));
    assert_eq!(me["signed_in_with"], "token");
    assert_eq!(browser.get("/").await.status, 200);
    assert_eq!(browser.get("/assets/app.js").await.status, 200);

    // The code works once.
    let again = Browser::of(&server).sign_in(&link.url).await;
    assert_eq!(again.status, 401);
    assert!(again.header("set-cookie").is_none());
    assert!(again.body.contains("expired or was used"), "{}", again.body);
    assert!(again.body.contains("run <code>rmuq ui</code> again") && !again.body.contains('`'), "{}", again.body);

    // Signed out, the cookie opens nothing.
    assert_eq!(browser.post("/logout").await.status, 303);
    assert_eq!(browser.get("/api/me").await.status, 401);
    server.handle.shutdown().await;
}

/// The headers Chromium sends with a form a dashboard page posts to
/// itself: the real origin under a `same-origin` referrer policy, `null`
/// under `no-referrer` (which a page loaded before that policy may still use).
fn form_post(origin: &str) -> Vec<(&'static str, String)> {
    vec![
        ("Origin", origin.to_string()),
        ("Sec-Fetch-Site", "same-origin".into()),
        ("Sec-Fetch-Mode", "navigate".into()),
        ("Content-Type", "application/x-www-form-urlencoded".into()),
    ]
}

#[tokio::test]
async fn forms_posted_as_a_browser_posts_them_sign_in_and_out_and_sign_out_ends_the_session() {
    let server = dashboard(|_| {}).await;
    let mut browser = Browser::of(&server);
    let token = format!("token={}", token_of("ann"));
    for origin in [browser.origin(), "null".to_string()] {
        let signed = browser.send("POST", "/login", &form_post(&origin), &token).await;
        assert_eq!((signed.status, signed.header("location")), (303, Some("/")), "Origin {origin}: {}", signed.body);
    }
    let mut cross = form_post("null");
    cross[1].1 = "cross-site".into();
    let refused = browser.send("POST", "/login", &cross, &token).await;
    assert_eq!(refused.status, 403, "a form another site posts, its origin withheld");
    let mut elsewhere = form_post("http://evil.example");
    elsewhere[1].1 = "cross-site".into();
    assert_eq!(browser.send("POST", "/login", &elsewhere, &token).await.status, 403);

    let signed = browser.send("POST", "/login", &form_post("null"), &token).await;
    let cookie = signed.header("set-cookie").unwrap().split(';').next().unwrap().to_string();
    browser.cookie = Some(cookie.clone());
    let other_tab = Browser { addr: browser.addr, cookie: Some(cookie) };
    assert_eq!(other_tab.get("/api/me").await.status, 200);
    let out = browser.send("POST", "/logout", &form_post("null"), "").await;
    assert_eq!((out.status, out.header("location")), (303, Some("/login")), "{}", out.body);
    assert!(out.header("set-cookie").unwrap().contains("Max-Age=0"), "the browser forgets the cookie");
    // The server forgot the session: the same cookie, as another tab still sends it, opens nothing.
    assert_eq!(other_tab.get("/api/me").await.status, 401);
    assert_eq!(other_tab.get("/").await.header("location"), Some("/login"));
    server.handle.shutdown().await;
}

#[tokio::test]
async fn the_socket_signs_in_its_os_user_and_a_server_without_a_dashboard_says_so() {
    let server = dashboard(|_| {}).await;
    let mut socket = server.socket_client().await;
    let request = tonic::Request::new(v1::CreateLoginLinkRequest {});
    let link = socket.create_login_link(request).await.unwrap().into_inner();
    let me = rmuq_server::os_user::name_of(rmuq_server::os_user::current_uid());
    assert_eq!(link.owner, me);
    let mut browser = Browser::of(&server);
    assert_eq!(browser.sign_in(&link.url).await.status, 303);
    let shown = browser.get("/api/me").await.json();
    assert_eq!((shown["owner"].as_str(), shown["signed_in_with"].as_str()), (Some(me.as_str()), Some("socket")));
    server.handle.shutdown().await;

    let plain = TestServer::start(|_| {}).await;
    assert!(plain.handle.dashboard_url().is_none());
    let refused = plain.client().await.create_login_link(from("ann", v1::CreateLoginLinkRequest {})).await;
    let refused = refused.unwrap_err();
    assert_eq!(refused.code(), Code::FailedPrecondition);
    assert_eq!(error::reason_of(&refused).as_deref(), Some(reason::NO_DASHBOARD));
    assert!(refused.message().contains("--http"), "{}", refused.message());
    plain.handle.shutdown().await;
}

#[tokio::test]
async fn a_token_signs_in_through_the_form_until_it_is_revoked() {
    let server = dashboard(|_| {}).await;
    let mut browser = Browser::of(&server);
    let form = |token: &str| format!("token={token}");
    let headers = || vec![("Origin", browser.origin()), ("Content-Type", "application/x-www-form-urlencoded".into())];
    let wrong = browser.send("POST", "/login", &headers(), &form("rmuq_nonsense")).await;
    assert_eq!(wrong.status, 401);
    assert!(wrong.body.contains("malformed token"), "{}", wrong.body);
    let cross =
        browser.send("POST", "/login", &[("Origin", "http://evil.example".into())], &form(&token_of("bob"))).await;
    assert_eq!(cross.status, 403, "a login posted from another site");
    let signed = browser.send("POST", "/login", &headers(), &form(&token_of("bob"))).await;
    assert_eq!(signed.status, 303);
    browser.cookie = Some(signed.header("set-cookie").unwrap().split(';').next().unwrap().into());
    assert_eq!(browser.get("/api/me").await.json()["owner"], "bob");

    // Revoked, the token's session ends at its next request, as a gRPC call would be refused.
    let db = server._dir.path().join("rmuq.db");
    let store = rmuq_server::store::Location::of(&db).open_beside_server().await.unwrap();
    let bob = store.tokens().await.unwrap().into_iter().find(|t| t.owner == "bob").unwrap();
    assert!(store.revoke_token(bob.id, 1).await.unwrap());
    assert_eq!(browser.get("/api/me").await.status, 401);
    server.handle.shutdown().await;
}

#[tokio::test]
async fn other_hosts_and_cross_site_requests_are_refused() {
    let server = dashboard(|config| config.http_hosts = vec!["rmuq.lab.example".into()]).await;
    let mut client = server.client().await;
    let mut browser = signed_in(&server, "ann").await;
    let host = |h: &str| vec![("Host", h.to_string())];
    for refused in ["evil.example", "127.0.0.1.evil.example:80", "localhost.evil.example"] {
        let answer = browser.send("GET", "/api/me", &host(refused), "").await;
        assert_eq!(answer.status, 421, "{refused}: {}", answer.body);
    }
    for allowed in ["localhost", "rmuq.lab.example", "RMUQ.lab.example:8443", &browser.host()] {
        assert_eq!(browser.send("GET", "/api/me", &host(allowed), "").await.status, 200, "{allowed}");
    }
    let study = create(&mut client, "ann", &long(1)).await;
    let id = study.name.trim_start_matches("studies/");
    let cancel = format!("/api/studies/{id}/cancel");
    for headers in [
        vec![("Origin", "http://evil.example".to_string())],
        vec![("Origin", format!("http://127.0.0.1:{}", browser.addr.port() + 1))],
        vec![("Sec-Fetch-Site", "same-site".to_string())],
        vec![],
    ] {
        let answer = browser.send("POST", &cancel, &headers, "").await;
        assert_eq!(answer.status, 403, "{headers:?}: {}", answer.body);
    }
    let cross_read = browser.send("GET", "/api/me", &[("Sec-Fetch-Site", "cross-site".into())], "").await;
    assert_eq!(cross_read.status, 403);
    let navigation = [("Sec-Fetch-Site", "cross-site".to_string()), ("Sec-Fetch-Mode", "navigate".to_string())];
    assert_eq!(browser.send("GET", "/", &navigation, "").await.status, 200, "a link from elsewhere lands");
    let state = get(&mut client, &study.name).await.state;
    assert_ne!(state, v1::State::Cancelled as i32, "no refused request cancelled it");

    // A login link followed from another page is refused, and stays unused.
    let link = login_link(&mut client, "ann").await;
    assert!(link.url.starts_with("http://rmuq.lab.example/login?code="), "the first configured name: {}", link.url);
    let path = &link.url[link.url.find("/login?").unwrap()..];
    let followed = browser.send("GET", path, &[("Sec-Fetch-Site", "cross-site".into())], "").await;
    assert_eq!(followed.status, 403);
    browser.cookie = None;
    assert_eq!(browser.sign_in(&link.url).await.status, 303, "the refused exchange used nothing");

    let same = browser.post(&cancel).await;
    assert_eq!(same.status, 200, "{}", same.body);
    assert_eq!(same.json()["state"], "cancelled");
    server.handle.shutdown().await;
}

async fn get(client: &mut Client, name: &str) -> v1::StudyRecord {
    client.get_study(from("ops", v1::GetStudyRequest { name: name.into() })).await.unwrap().into_inner()
}

fn listed_ids(answer: &Answer) -> Vec<i64> {
    answer.json()["studies"].as_array().unwrap().iter().map(|s| s["id"].as_i64().unwrap()).collect()
}

#[tokio::test]
async fn pages_follow_the_grpc_visibility_and_owner_rules() {
    let server = dashboard(|config| config.access.visibility = Visibility::Owner).await;
    let mut client = server.client().await;
    let anns = create(&mut client, "ann", &long(2)).await;
    let bobs = create(&mut client, "bob", SMALL).await;
    let id = |r: &v1::StudyRecord| r.name.trim_start_matches("studies/").parse::<i64>().unwrap();
    let (ann_id, bob_id) = (id(&anns), id(&bobs));
    let bob = signed_in(&server, "bob").await;
    assert_eq!(listed_ids(&bob.get("/api/studies").await), vec![bob_id]);
    assert!(listed_ids(&bob.get("/api/studies?owner=ann").await).is_empty(), "nobody else's studies");
    for path in ["", "/stats", "/events", "/stats.csv", "/summary.json"] {
        let answer = bob.get(&format!("/api/studies/{ann_id}{path}")).await;
        assert_eq!(answer.status, 404, "{path}: {}", answer.body);
        assert_eq!(answer.json()["reason"], reason::STUDY_NOT_FOUND);
    }
    assert_eq!(bob.post(&format!("/api/studies/{ann_id}/cancel")).await.status, 404);
    assert_eq!(bob.post(&format!("/api/studies/{ann_id}/delete")).await.status, 404);
    let ops = signed_in(&server, "ops").await;
    let all = listed_ids(&ops.get("/api/studies").await);
    assert!(all.contains(&ann_id) && all.contains(&bob_id), "an admin sees everyone's");
    let ann = signed_in(&server, "ann").await;
    let mine = ann.get(&format!("/api/studies/{ann_id}")).await.json();
    assert_eq!((mine["owner"].as_str(), mine["may_change"].as_bool()), (Some("ann"), Some(true)));
    assert_eq!(mine["metrics"][0], "e_x");
    assert_eq!(get(&mut client, &anns.name).await.owner, "ann");
    assert_ne!(get(&mut client, &anns.name).await.state, v1::State::Cancelled as i32);
    server.handle.shutdown().await;

    // With every study visible, another owner reads but may not cancel.
    let server = dashboard(|_| {}).await;
    let mut client = server.client().await;
    let anns = create(&mut client, "ann", &long(3)).await;
    let ann_id = id(&anns);
    let bob = signed_in(&server, "bob").await;
    let seen = bob.get(&format!("/api/studies/{ann_id}")).await.json();
    assert_eq!((seen["owner"].as_str(), seen["may_change"].as_bool()), (Some("ann"), Some(false)));
    let refused = bob.post(&format!("/api/studies/{ann_id}/cancel")).await;
    assert_eq!(refused.status, 403);
    assert_eq!(refused.json()["reason"], reason::NOT_OWNER);
    assert_eq!(refused.json()["error"], format!("only the owner (ann) or an admin may cancel studies/{ann_id}"));
    let refused = bob.post(&format!("/api/studies/{ann_id}/delete")).await;
    assert_eq!((refused.status, refused.json()["reason"].as_str()), (403, Some(reason::NOT_OWNER)));
    let ops = signed_in(&server, "ops").await;
    let cancelled = ops.post(&format!("/api/studies/{ann_id}/cancel")).await;
    assert_eq!((cancelled.status, cancelled.json()["state"].as_str()), (200, Some("cancelled")));
    let deleted = ops.post(&format!("/api/studies/{ann_id}/delete")).await;
    assert_eq!(deleted.status, 200, "{}", deleted.body);
    assert_eq!(bob.get(&format!("/api/studies/{ann_id}")).await.status, 404);
    server.handle.shutdown().await;
}

/// Waits until study `name` has ended.
async fn finished(client: &mut Client, name: &str) -> v1::StudyRecord {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let record = get(client, name).await;
        if record.state >= v1::State::Succeeded as i32 {
            return record;
        }
        assert!(Instant::now() < deadline, "{name} did not finish");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

fn floats(value: &Value) -> Vec<Option<f64>> {
    value.as_array().unwrap().iter().map(Value::as_f64).collect()
}

#[tokio::test]
async fn columns_and_downloads_hold_the_engines_numbers() {
    let server = dashboard(|_| {}).await;
    let mut client = server.client().await;
    let study = create(&mut client, "ann", SMALL).await;
    let record = finished(&mut client, &study.name).await;
    assert_eq!(record.state, v1::State::Succeeded as i32);
    let id = study.name.trim_start_matches("studies/");
    let ann = signed_in(&server, "ann").await;
    let (windows, summary) = direct(SMALL);
    let steps = steps(&windows);

    let stats = ann.get(&format!("/api/studies/{id}/stats?metric=e_phi&points=1000")).await.json();
    assert_eq!((stats["metric"].as_str(), stats["every"].as_u64()), (Some("e_phi"), Some(1)));
    assert_eq!(stats["step"].as_array().unwrap().len(), steps.len());
    let series = stats["series"].as_array().unwrap();
    let names: Vec<&str> = series.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["nominal", "parametric", "random_matrix"]);
    for (k, s) in series.iter().enumerate() {
        let want: Vec<Option<f64>> =
            steps.iter().map(|step| step.series[k].stats.as_ref().map(|st| st.metrics[1].p95)).collect();
        assert_eq!(floats(&s["p95"]), want, "{} p95, to the bit", names[k]);
    }
    let coarse = ann.get(&format!("/api/studies/{id}/stats?metric=e_phi&points=100")).await.json();
    assert_eq!((coarse["every"].as_u64(), coarse["metrics"][0].as_str()), (Some(2), Some("e_x")));
    let parametric = &series[1];
    let (fine_max, coarse_max) = (floats(&parametric["max"]), floats(&coarse["series"][1]["max"]));
    assert_eq!(coarse_max.len(), fine_max.len().div_ceil(2));
    for (k, pair) in fine_max.chunks(2).enumerate() {
        let widest = pair.iter().flatten().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(coarse_max[k], Some(widest), "a bucket's max is its steps' largest");
    }
    let refused = ann.get(&format!("/api/studies/{id}/stats?metric=nonsense")).await;
    assert_eq!(refused.status, 400);
    assert!(refused.json()["error"].as_str().unwrap().contains("metric must be one of e_x, e_phi"), "{}", refused.body);
    assert_eq!(ann.get(&format!("/api/studies/{id}/stats?points=5")).await.status, 400);

    let csv = ann.get(&format!("/api/studies/{id}/stats.csv")).await;
    assert_eq!(csv.header("content-disposition"), Some(&*format!("attachment; filename=\"study-{id}-stats.csv\"")));
    let mut want = format!("{}\n", rmuq::report::STATS_HEADER).into_bytes();
    let metrics = {
        use rmuq::Mechanism;
        rmuq::AnyMechanism::builtin("prrr3").expect("a built-in").metric_names()
    };
    for w in &windows {
        rmuq::report::write_stats(&mut want, &metrics, w).unwrap();
    }
    assert!(csv.body.as_bytes() == want.as_slice(), "stats.csv is the CLI's, byte for byte");
    let schedule = ann.get(&format!("/api/studies/{id}/schedule.csv")).await;
    assert!(schedule.body.starts_with(rmuq::report::SCHEDULE_HEADER), "{}", schedule.body);
    assert_eq!(schedule.body.lines().count(), steps.len() + 1);
    let shown = ann.get(&format!("/api/studies/{id}/summary.json")).await;
    let shown: Value = serde_json::from_str(&shown.body).unwrap();
    let want: Value = serde_json::from_str(&rmuq::report::summary_json(&summary)).unwrap();
    assert_eq!(shown["series"], want["series"]);
    let detail = ann.get(&format!("/api/studies/{id}")).await.json();
    assert_eq!(detail["summary"]["series"], want["series"]);
    assert_eq!(detail["state"], "succeeded");
    server.handle.shutdown().await;
}

/// Reads a live page's events until its `end`: each `window` event's bucket
/// numbers, steps, and the parametric series' mean.
async fn live_events(browser: &Browser, path: &str, extra: &str) -> (Vec<Value>, Vec<String>) {
    let mut stream = TcpStream::connect(browser.addr).await.unwrap();
    let request = format!(
        "GET {path} HTTP/1.1\r\nHost: {}\r\nCookie: {}\r\nAccept: text/event-stream\r\n{extra}\r\n",
        browser.host(),
        browser.cookie.as_deref().unwrap()
    );
    stream.write_all(request.as_bytes()).await.unwrap();
    let mut raw = Vec::new();
    let mut buffer = [0u8; 1 << 16];
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let text = String::from_utf8_lossy(&raw);
        if text.contains("event: end") {
            break;
        }
        assert!(Instant::now() < deadline, "the stream did not end: {text}");
        let n = tokio::time::timeout(Duration::from_secs(60), stream.read(&mut buffer)).await.unwrap().unwrap();
        assert!(n > 0, "the stream closed before its end: {text}");
        raw.extend_from_slice(&buffer[..n]);
    }
    let text = String::from_utf8_lossy(&raw).into_owned();
    let (head, body) = text.split_once("\r\n\r\n").unwrap();
    assert!(head.to_ascii_lowercase().contains("content-type: text/event-stream"), "{head}");
    let mut windows = Vec::new();
    let mut names = Vec::new();
    for block in body.split("\n\n") {
        let name = block.lines().find_map(|l| l.strip_prefix("event: "));
        let data = block.lines().find_map(|l| l.strip_prefix("data: "));
        if let (Some(name), Some(data)) = (name, data) {
            names.push(name.to_string());
            if name == "window" {
                windows.push(serde_json::from_str(data).unwrap());
            }
        }
    }
    (windows, names)
}

#[tokio::test]
async fn a_live_page_appends_buckets_that_add_up_to_a_reload() {
    let server = dashboard(|_| {}).await;
    let mut client = server.client().await;
    let ahead = create(&mut client, "ann", &long(4)).await;
    let study = create(&mut client, "ann", SMALL).await;
    let id = study.name.trim_start_matches("studies/");
    let ann = signed_in(&server, "ann").await;
    // Opened while the study waits behind another, so that every window arrives live.
    let events = format!("/api/studies/{id}/events?metric=e_x&every=4&from=0");
    let reader = live_events(&ann, &events, "");
    let cancel = async {
        tokio::time::sleep(Duration::from_millis(300)).await;
        ann.post(&format!("/api/studies/{}/cancel", ahead.name.trim_start_matches("studies/"))).await
    };
    let ((windows, names), cancelled) = tokio::join!(reader, cancel);
    assert_eq!(cancelled.status, 200);
    assert_eq!(names.first().map(String::as_str), Some("state"));
    assert!(names.contains(&"summary".to_string()), "{names:?}");
    assert!(windows.len() > 1, "{} window events", windows.len());

    // Splice them as the page does: each replaces from its first bucket on.
    let mut mean: Vec<Option<f64>> = Vec::new();
    let mut step: Vec<u64> = Vec::new();
    for w in &windows {
        let at = w["bucket"].as_u64().unwrap() as usize;
        assert!(at <= step.len(), "no gap");
        mean.truncate(at);
        step.truncate(at);
        mean.extend(floats(&w["series"][1]["mean"]));
        step.extend(w["step"].as_array().unwrap().iter().map(|s| s.as_u64().unwrap()));
    }
    let reload = ann.get(&format!("/api/studies/{id}/stats?metric=e_x&points=1000")).await.json();
    assert_eq!(reload["every"], 1);
    let every4: Vec<u64> = (0..reload["step"].as_array().unwrap().len() as u64).step_by(4).collect();
    assert_eq!(step, every4, "one bucket per 4 steps, each once");
    let want: Vec<Option<f64>> = floats(&reload["series"][1]["mean"]).into_iter().step_by(4).collect();
    assert_eq!(mean, want, "a bucket's mean is its first step's");

    // A page that reconnects resumes from the bucket of its last event's step.
    let resumed = format!("/api/studies/{id}/events?metric=e_x&every=4&from=0");
    let (again, _) = live_events(&ann, &resumed, "Last-Event-ID: 9\r\n").await;
    assert_eq!(again[0]["bucket"], 2, "steps 8 to 11");
    assert_eq!(again[0]["step"][0], 8);
    let bad = ann.get(&format!("/api/studies/{id}/events?every=0")).await;
    assert_eq!(bad.status, 400);
    server.handle.shutdown().await;
}

/// The paper's robot on a short task, run until `e_x` is precise: both
/// uncertain series take more samples than the pilot's 30.
const PRECISE: &str = "name = \"precise\"\nsamples = 30\nseed = 11\nwindow_steps = 7\n[mechanism]\nkind = \"prrr3\"\n\
     [task]\nz0 = [0.3, 0.3, 0.0, 0.05]\nz_end = [0.4, 0.4, 0.0, 0.05]\nt_end = 0.1\ndt = 0.005\n\
     trajectory = \"quintic\"\nduration = 0.4\nkp = [15, 15, 15, 15]\nkd = [5, 5, 5, 5]\n\
     [uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 23\n\
     [precision]\nmetric = \"e_x\"\nabsolute = 4e-5\nrelative = 0.05\nt = [0.05, 0.1]\nblock = 10\nmax_samples = 400\n";

#[tokio::test]
async fn a_study_run_until_precise_shows_its_pilot_and_checks_live_and_every_axis_its_unit() {
    let server = dashboard(|_| {}).await;
    let mut client = server.client().await;
    let ahead = create(&mut client, "ann", &long(5)).await;
    let study = create(&mut client, "ann", PRECISE).await;
    let id = study.name.trim_start_matches("studies/");
    let ann = signed_in(&server, "ann").await;
    let detail = ann.get(&format!("/api/studies/{id}")).await.json();
    let metrics: Vec<&str> = detail["metrics"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    let axes: Vec<&str> = detail["axes"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    assert_eq!(axes.len(), metrics.len());
    let axis = |m: &str| axes[metrics.iter().position(|x| *x == m).unwrap()];
    assert_eq!((axis("dev_x"), axis("e_phi"), axis("tau")), ("dev_x [m]", "e_φ [rad]", "τ [N m or N]"));
    assert_eq!(detail["default_metric"], "dev_x", "the spread, as `rmuq plot --figure uncertainty` shows it");

    // Opened while it waits, so that its pilot and checks arrive live.
    let path = format!("/api/studies/{id}/events?metric=e_x&every=1&from=0");
    let reader = live_events(&ann, &path, "");
    let cancel = async {
        tokio::time::sleep(Duration::from_millis(300)).await;
        ann.post(&format!("/api/studies/{}/cancel", ahead.name.trim_start_matches("studies/"))).await
    };
    let ((windows, names), _) = tokio::join!(reader, cancel);
    let pilot = names.iter().position(|n| n == "pilot").expect("the pilot's columns");
    let check = names.iter().position(|n| n == "precision").expect("a check point");
    let first_window = names.iter().position(|n| n == "window").expect("the final columns");
    assert!(pilot < check && check < first_window, "pilot, checks, then the final windows: {names:?}");
    assert!(!windows.is_empty());
    let record = finished(&mut client, &study.name).await;
    let summary = record.summary.unwrap();
    for s in &summary.series[1..] {
        let precision = s.precision.as_ref().expect("each uncertain series says how it stopped");
        assert_eq!(precision.samples, s.samples, "the samples the series used");
        assert!(s.samples >= 30 && (precision.reached || precision.budget_stopped));
    }
    server.handle.shutdown().await;
}

#[tokio::test]
async fn a_precise_studys_check_events_say_the_level_and_the_samples_of_each_series() {
    let server = dashboard(|_| {}).await;
    let mut client = server.client().await;
    let ahead = create(&mut client, "ann", &long(6)).await;
    let study = create(&mut client, "ann", PRECISE).await;
    let id = study.name.trim_start_matches("studies/");
    let ann = signed_in(&server, "ann").await;
    let mut stream = TcpStream::connect(ann.addr).await.unwrap();
    let request = format!(
        "GET /api/studies/{id}/events?metric=e_x HTTP/1.1\r\nHost: {}\r\nCookie: {}\r\n\r\n",
        ann.host(),
        ann.cookie.as_deref().unwrap()
    );
    stream.write_all(request.as_bytes()).await.unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    ann.post(&format!("/api/studies/{}/cancel", ahead.name.trim_start_matches("studies/"))).await;
    let mut raw = Vec::new();
    let mut buffer = [0u8; 1 << 16];
    while !String::from_utf8_lossy(&raw).contains("event: end") {
        let n = tokio::time::timeout(Duration::from_secs(60), stream.read(&mut buffer)).await.unwrap().unwrap();
        assert!(n > 0);
        raw.extend_from_slice(&buffer[..n]);
    }
    let text = String::from_utf8_lossy(&raw);
    let checks: Vec<Value> = text
        .split("\n\n")
        .filter(|b| b.contains("event: precision"))
        .map(|b| serde_json::from_str(b.lines().find_map(|l| l.strip_prefix("data: ")).unwrap()).unwrap())
        .collect();
    assert!(!checks.is_empty());
    for check in &checks {
        let names: Vec<&str> =
            check["series"].as_array().unwrap().iter().map(|s| s["series"].as_str().unwrap()).collect();
        assert_eq!(names, ["parametric", "random_matrix"]);
        let s = &check["series"][0];
        let level = s["level"].as_f64().unwrap();
        assert!(level > 0.95 && level < 1.0, "the confidence spent over the checks: {level}");
        assert!(s["check"].as_u64().unwrap() >= 1 && s["check"].as_u64() <= s["checks"].as_u64());
        assert!(s["samples"].as_u64().unwrap() >= 30 && s["target"].as_f64().unwrap() > 0.0);
        assert_eq!((s["metric"].as_str(), s["statistic"].as_str()), (Some("e_x"), Some("mean")));
    }
    let last = checks.last().unwrap();
    assert!(last["series"].as_array().unwrap().iter().all(|s| s["reached"] == true || s["budget_stopped"] == true));
    server.handle.shutdown().await;
}
