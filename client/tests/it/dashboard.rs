//! The dashboard end to end in a real headless browser: the pytest files
//! of client/tests/browser drive Debian's Chromium through Playwright
//! against a server started here (its gRPC on a socket and loopback TCP,
//! its dashboard on loopback port 0, each owner's studies visible to that
//! owner only), and sign in the way a user does, with `rmuq ui --no-open`.
//! The browser must be installed (`./tests/run`, the README's test command,
//! installs it): without it the test fails and says so.

use std::time::Duration;

use rmuq_server::identity::Visibility;
use rmuq_server::store::sqlite::SqliteStore;
use rmuq_server::store::{NewToken, Store};

#[test]
fn the_dashboard_works_in_a_real_browser() {
    let python = crate::python::venv();
    let dir = tempfile::tempdir().unwrap();
    let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let mut config = rmuq_server::Config {
        socket: Some(dir.path().join("rmuq.sock")),
        listen: Some("127.0.0.1:0".parse().unwrap()),
        http: Some("127.0.0.1:0".parse().unwrap()),
        db: dir.path().join("server.db"),
        threads: 2,
        max_running: 2,
        shutdown_grace: Duration::from_secs(5),
        ..rmuq_server::Config::default()
    };
    config.access.visibility = Visibility::Owner;
    let tokens: Vec<(&str, String)> = ["ann", "bob"].map(|o| (o, rmuq_server::token::generate().unwrap())).into();
    let server = runtime.block_on(async {
        let store = SqliteStore::open(&config.db).await.unwrap();
        for (owner, token) in &tokens {
            let hash = rmuq_server::token::hash(token);
            store.insert_token(NewToken { hash, owner: (*owner).into(), admin: false, create_time: 1 }).await.unwrap();
        }
        store.close().await.unwrap();
        rmuq_server::start(config).await.unwrap()
    });
    let shots = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("dashboard-screenshots");
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser");
    let output = python
        .with_path(&here)
        .command()
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "-x"])
        .arg(&here)
        .env("RMUQ_BIN", env!("CARGO_BIN_EXE_rmuq"))
        .env("RMUQ_TEST_GRPC", format!("http://{}", server.tcp_addr().unwrap()))
        .env("RMUQ_TEST_DASHBOARD", server.dashboard_url().unwrap())
        .env("RMUQ_TEST_TOKEN_ANN", &tokens[0].1)
        .env("RMUQ_TEST_TOKEN_BOB", &tokens[1].1)
        .env("RMUQ_TEST_SCREENSHOTS", &shots)
        .current_dir(dir.path())
        .output()
        .expect("pytest runs");
    runtime.block_on(server.shutdown());
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "the browser tests failed ({}; screenshots in {}):\n--- stdout\n{stdout}\n--- stderr\n{}",
        output.status,
        shots.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    println!("{}", stdout.lines().last().unwrap_or_default());
}

#[test]
fn rmuq_ui_says_when_the_server_serves_no_dashboard() {
    let server = crate::common::server::TestServer::start();
    let o = crate::common::run(&["--server", &server.address, "ui", "--no-open"]);
    assert_eq!(o.status.code(), Some(4), "{}", crate::common::stderr(&o));
    let said = crate::common::stderr(&o);
    assert!(said.contains("serves no dashboard") && said.contains("--http"), "{said}");
}
