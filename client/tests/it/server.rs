//! The command line against a real server started in the test (on a socket
//! in the test's directory, and on loopback port 0 with a token).

use std::time::{Duration, Instant};

use crate::common::server::{CuttingProxy, TestServer};
use crate::common::*;

/// `rmuq --server ADDRESS args...`
fn at(server: &str, args: &[&str]) -> std::process::Output {
    rmuq().arg("--server").arg(server).args(args).output().unwrap()
}

/// `rmuq --server ADDRESS args...` with `token` in RMUQ_TOKEN.
fn with_token(server: &str, token: &str, args: &[&str]) -> std::process::Output {
    rmuq().env("RMUQ_TOKEN", token).arg("--server").arg(server).args(args).output().unwrap()
}

/// The login name of this process: the owner the socket reports.
fn me() -> String {
    rmuq_server::os_user::name_of(rmuq_server::os_user::current_uid())
}

/// A study long enough to still be running when it is cancelled.
const LONG: &str = "name = \"long\"\nsamples = 400\n[uncertainty]\nmodel = \"compare\"\n\
                    [uncertainty.calibration]\nsamples = 400\n";

/// `rmuq --server ADDRESS args...` with no token at all.
fn at_tcp_without_token(server: &str, args: &[&str]) -> std::process::Output {
    at(server, args)
}

fn state(server: &str, id: &str) -> String {
    let o = at(server, &["status", id]);
    ok(&o);
    stdout(&o).lines().find_map(|l| l.trim().strip_prefix("state: ").map(str::to_string)).unwrap()
}

fn wait_for_state(server: &str, id: &str, want: &str) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while state(server, id) != want {
        assert!(Instant::now() < deadline, "study {id} never reached {want}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// summary.json without the two fields that measure time.
fn summary_without_timing(dir: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("wall_seconds");
    o.remove("sample_steps_per_second");
    v
}

#[test]
fn run_via_the_server_writes_the_same_bytes_as_a_local_run() {
    let server = TestServer::start();
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let (remote, local) = (dir.path().join("remote"), dir.path().join("local"));
    let o = at(&server.address, &["run", study.to_str().unwrap(), "--out", remote.to_str().unwrap()]);
    ok(&o);
    assert!(stderr(&o).contains(&format!("created on {}", server.address)), "{}", stderr(&o));
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", local.to_str().unwrap(), "-q"]));
    for file in ["stats.csv", "schedule.csv"] {
        let (a, b) = (std::fs::read(remote.join(file)).unwrap(), std::fs::read(local.join(file)).unwrap());
        assert!(a == b, "{file} differs between the server run and the local run");
    }
    assert_eq!(summary_without_timing(&remote), summary_without_timing(&local));
    for fig in ["fig2-nominal.png", "fig3-schedule.svg", "fig4-errors.png"] {
        assert!(remote.join(fig).exists(), "{fig}");
    }
}

#[test]
fn submit_watch_status_list_export_plot_cancel_delete() {
    let server = TestServer::start();
    let s = server.address.as_str();
    let dir = tempfile::tempdir().unwrap();
    let tiny = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let long = study(dir.path(), "long.toml", LONG);

    // submit prints the id alone; watch follows it to the end and writes its files.
    let o = rmuq().args(["--server", s, "--owner", "mallory", "submit", tiny.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(4), "another owner cannot be claimed: {}", stderr(&o));
    assert!(stderr(&o).contains("OWNER_MISMATCH"), "{}", stderr(&o));
    let o = at(s, &["submit", tiny.to_str().unwrap()]);
    ok(&o);
    let id = stdout(&o).trim().to_string();
    assert!(!id.is_empty() && !id.contains(char::is_whitespace), "{id:?}");
    // ... and its work on stderr: samples × reported steps.
    let told = format!("queued {id}: {} sample-steps, ", 6 * TINY_STEPS);
    assert!(stderr(&o).contains(&told), "{told:?} in {}", stderr(&o));
    let watched = dir.path().join("watched");
    let o = at(s, &["watch", &id, "--out", watched.to_str().unwrap()]);
    ok(&o);
    assert!(stderr(&o).contains("step 61/61"), "{}", stderr(&o));
    let local = dir.path().join("local");
    ok(&run(&["run", "--local", tiny.to_str().unwrap(), "--out", local.to_str().unwrap(), "-q", "--no-figures"]));
    assert!(std::fs::read(watched.join("stats.csv")).unwrap() == std::fs::read(local.join("stats.csv")).unwrap());

    let status = stdout(&at(s, &["status", &id]));
    let owner = format!("owner: {}", me());
    for line in ["state: succeeded", "steps: 61/61", &owner, "name: tiny-compare", "random_matrix: final e_x"] {
        assert!(status.contains(line), "{line:?} in\n{status}");
    }

    // export: csv is stats.csv byte for byte; jsonl has one object per step.
    let csv = dir.path().join("e.csv");
    ok(&at(s, &["export", &id, "--format", "csv", "--out", csv.to_str().unwrap()]));
    assert!(std::fs::read(&csv).unwrap() == std::fs::read(local.join("stats.csv")).unwrap());
    let jsonl = dir.path().join("e.jsonl");
    ok(&at(s, &["export", &id, "--format", "jsonl", "--out", jsonl.to_str().unwrap()]));
    let steps: Vec<serde_json::Value> =
        std::fs::read_to_string(&jsonl).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(steps.len(), TINY_STEPS);
    for (k, step) in steps.iter().enumerate() {
        assert_eq!(step["step"], k as u64);
        assert_eq!(step["series"].as_array().unwrap().len(), 3);
    }

    // plot from the server, at the requested size.
    let png = dir.path().join("fig.png");
    let size = ["--width", "800", "--height", "600"];
    ok(&at(s, &[&["plot", &id, "--figure", "errors", "--out", png.to_str().unwrap()][..], &size].concat()));
    assert_eq!(png_size(&png), (800, 600));

    // cancel: a running study, then a queued one behind a second long
    // study, both of a TCP user (the token's owner, `tester`), who alone
    // (besides admins) may cancel them.
    let tcp = (server.tcp.as_str(), server.token.as_str());
    let submit_long = || {
        let o = with_token(tcp.0, tcp.1, &["submit", long.to_str().unwrap()]);
        ok(&o);
        stdout(&o).trim().to_string()
    };
    let running = submit_long();
    let queued = submit_long();
    wait_for_state(s, &running, "running");
    assert_eq!(state(s, &queued), "queued");
    let o = at_tcp_without_token(tcp.0, &["status", &queued]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(stderr(&o).contains("TOKEN_REQUIRED"), "{}", stderr(&o));
    for id in [&queued, &running] {
        let o = with_token(tcp.0, tcp.1, &["cancel", id]);
        ok(&o);
        assert_eq!(stdout(&o).trim(), format!("{id}: cancelled"));
    }
    // A finished study cannot be cancelled: one line, the reason, exit code 4.
    let o = at(s, &["cancel", &id]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert_eq!(stderr(&o).lines().count(), 1);
    assert!(stderr(&o).contains("STUDY_FINISHED"), "{}", stderr(&o));

    // list: everyone's by default, filters by state and by owner.
    let all = stdout(&at(s, &["list"]));
    assert_eq!(all.lines().count(), 4, "a header and three studies:\n{all}");
    let cancelled = stdout(&at(s, &["list", "--state", "cancelled"]));
    assert_eq!(cancelled.lines().count(), 3, "{cancelled}");
    let mine = stdout(&at(s, &["list", "--mine"]));
    assert_eq!(mine.lines().count(), 2, "{mine}");
    assert!(mine.contains(&me()) && !mine.contains("tester"), "{mine}");

    // delete, then the study is gone.
    ok(&with_token(tcp.0, tcp.1, &["delete", &running]));
    let o = at(s, &["status", &running]);
    assert_eq!(o.status.code(), Some(4));
    assert!(stderr(&o).contains("STUDY_NOT_FOUND"), "{}", stderr(&o));
    // Watching a cancelled study ends with its reason and exit code 5.
    let o = at(s, &["watch", &queued]);
    assert_eq!(o.status.code(), Some(5), "{}\n{}", stdout(&o), stderr(&o));
}

#[test]
fn a_study_the_server_refuses_is_one_line_naming_the_field() {
    let limits = rmuq_server::Limits { max_samples: 10, ..rmuq_server::Limits::default() };
    let server = TestServer::with_limits(limits);
    let dir = tempfile::tempdir().unwrap();
    // Valid on this machine (so the local check passes), too big for this server.
    let study = study(dir.path(), "big.toml", "samples = 20\n[task]\nt_end = 0.05\n");
    for args in [vec!["submit", study.to_str().unwrap()], vec!["run", study.to_str().unwrap(), "--out", "unused"]] {
        let o = at(&server.address, &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("invalid study: samples: must be between 1 and 10 (got 20)"), "{err}");
    }
}

#[test]
fn a_watch_cut_mid_stream_resumes_without_gap_or_duplicate() {
    let server = TestServer::start();
    let dir = tempfile::tempdir().unwrap();
    let text = TINY_COMPARE.replace("t_end = 0.3", "t_end = 1.0").replace("window_steps = 10", "window_steps = 5");
    let study = study(dir.path(), "tiny.toml", &text);
    let o = at(&server.address, &["submit", study.to_str().unwrap()]);
    ok(&o);
    let id = stdout(&o).trim().to_string();
    // Two cuts, each after about 30 kB of the stream (the whole stream is several times that).
    let proxy = CuttingProxy::start(server.socket(), 2, 30_000);
    let watched = dir.path().join("watched");
    let o = rmuq()
        .env("RMUQ_TOKEN", &server.token)
        .args(["--server", &proxy.address, "watch", &id, "--out", watched.to_str().unwrap()])
        .output()
        .unwrap();
    ok(&o);
    assert_eq!(proxy.cut.load(std::sync::atomic::Ordering::SeqCst), 2, "the proxy cut both connections");
    let resumed = stderr(&o).matches("resumed at step").count();
    assert_eq!(resumed, 2, "{}", stderr(&o));
    let local = dir.path().join("local");
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", local.to_str().unwrap(), "-q", "--no-figures"]));
    let (a, b) = (std::fs::read(watched.join("stats.csv")).unwrap(), std::fs::read(local.join("stats.csv")).unwrap());
    assert!(a == b, "the resumed watch wrote a gap or a duplicate ({} vs {} bytes)", a.len(), b.len());
}

#[test]
fn run_with_no_server_starts_an_embedded_one() {
    // The embedded path is taken only when nothing answers at the local
    // socket: point it at an empty runtime directory.
    let dir = tempfile::tempdir().unwrap();
    let runtime = dir.path().join("runtime");
    std::fs::create_dir(&runtime).unwrap();
    assert!(!std::path::Path::new("/run/rmuq/rmuq.sock").exists(), "a system server runs here; this test needs none");
    let study = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let data = dir.path().join("data");
    let out = dir.path().join("out");
    let o = rmuq()
        .env("RMUQ_DATA_DIR", &data)
        .env("XDG_RUNTIME_DIR", &runtime)
        .args(["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "2"])
        .output()
        .unwrap();
    ok(&o);
    let text = stderr(&o);
    let socket = runtime.join("rmuq/rmuq.sock");
    let note = format!("no server answers at unix://{}: started an embedded server at unix://", socket.display());
    assert!(text.contains(&note), "{text}");
    assert!(!text.contains("http://"), "no TCP port is opened: {text}");
    assert!(data.join("server.db").exists(), "the embedded server keeps its database in the data directory");
    let local = dir.path().join("local");
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", local.to_str().unwrap(), "-q", "--no-figures"]));
    assert!(std::fs::read(out.join("stats.csv")).unwrap() == std::fs::read(local.join("stats.csv")).unwrap());
    assert!(std::fs::read(out.join("schedule.csv")).unwrap() == std::fs::read(local.join("schedule.csv")).unwrap());
    assert_eq!(png_size(&out.join("fig4-errors.png")), (1200, 800));
}

#[test]
fn a_diverging_study_run_on_a_server_reports_its_loss_as_a_local_run_does() {
    let server = TestServer::start();
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "lossy.toml", LOSSY);
    let (remote, local) = (dir.path().join("remote"), dir.path().join("local"));
    let o = at(&server.address, &["run", study.to_str().unwrap(), "--out", remote.to_str().unwrap(), "--no-figures"]);
    ok(&o);
    let l = run(&["run", "--local", study.to_str().unwrap(), "--out", local.to_str().unwrap(), "--no-figures"]);
    ok(&l);
    assert_eq!(summary_without_timing(&remote), summary_without_timing(&local));
    let summary = summary_without_timing(&remote);
    let rm = summary["series"].as_array().unwrap().iter().find(|s| s["series"] == "random_matrix").unwrap();
    let loss = format!("{} of 24 lost from step {}", rm["lost"], rm["first_lost_step"]);
    assert!(rm["lost"].as_u64().unwrap() > 0 && rm["e_x_mean_integral"].is_null(), "{rm}");
    for output in [&o, &l] {
        assert!(stdout(output).contains(&loss), "{}", stdout(output));
        assert!(stderr(output).contains(&format!("warning: random_matrix: {loss}")), "{}", stderr(output));
    }
    // The record shows it too.
    let id = stderr(&o).lines().find_map(|l| l.split("study ").nth(1)?.split(' ').next().map(str::to_string)).unwrap();
    let status = stdout(&at(&server.address, &["status", &id]));
    assert!(status.contains(&format!("integral of mean e_x n/a, {loss}")), "{status}");
}

#[test]
fn an_engine_panic_on_a_server_fails_the_study_with_one_error_line() {
    // An embedded server, so that the fault is in the server's environment
    // (the command's own process) and in no other test's.
    let dir = tempfile::tempdir().unwrap();
    let runtime = dir.path().join("runtime");
    std::fs::create_dir(&runtime).unwrap();
    let study = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let out = dir.path().join("out");
    let started = Instant::now();
    let o = rmuq()
        .env(INJECTED_PANIC.0, INJECTED_PANIC.1)
        .env_remove("RUST_BACKTRACE")
        .env("RMUQ_DATA_DIR", dir.path().join("data"))
        .env("XDG_RUNTIME_DIR", &runtime)
        .args(["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert!(started.elapsed() < Duration::from_secs(30), "{:?}", started.elapsed());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        stderr(&o),
        "error: the engine failed: injected panic at step 3 (on the server: ENGINE_FAILED)\n",
        "one line, no panic report"
    );
}
