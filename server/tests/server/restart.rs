//! A server process killed or stopped mid-study: on the next start the study
//! reruns and completes with the same bytes, and a resumed watch sees every
//! step exactly once.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use rmuq_proto::v1::{self, State};
use tonic::Code;

use crate::support::*;

/// Reads a watch until it has at least `steps` steps (or it ends).
async fn watch_some(
    client: &mut Client,
    name: &str,
    steps_wanted: usize,
) -> (Watched, tonic::Streaming<v1::WatchStudyResponse>) {
    let request = v1::WatchStudyRequest { name: name.into(), from_step: 0 };
    let mut stream = client.watch_study(request).await.unwrap().into_inner();
    let mut watched = Watched::default();
    while steps(&watched.windows).len() < steps_wanted {
        let message = stream.message().await.unwrap().expect("the study is still running");
        record(&mut watched, message.event.unwrap());
    }
    (watched, stream)
}

/// The server's results for `name` equal a direct engine run.
async fn assert_identical_to_direct(
    client: &mut Client,
    name: &str,
    (windows, summary): &(Vec<rmuq::Window>, rmuq::RunSummary),
) {
    let replay = watch(client, name, 0).await;
    assert_eq!(csv(&replay.windows), csv(windows), "byte-identical statistics");
    let mut got = replay.summary();
    got.wall_seconds = summary.wall_seconds;
    got.sample_steps_per_second = summary.sample_steps_per_second;
    assert_eq!(got, *summary);
}

/// Kills a server once it has streamed `after_steps` steps of `study`,
/// starts another on the same database, and checks that the rerun gives a
/// resumed watch every step once, in order, as a direct run computes them.
/// Returns the second server (alive while its client is used), a client,
/// the study's name and the direct run.
async fn kill_mid_study(
    db: &Path,
    study: &str,
    after_steps: usize,
) -> (ServerProcess, Client, String, (Vec<rmuq::Window>, rmuq::RunSummary)) {
    let first = ServerProcess::start(db).await;
    let mut client = connect(&first.url).await;
    let name = create(&mut client, "ann", study).await.name;
    let (mut seen, _stream) = watch_some(&mut client, &name, after_steps).await;
    drop(first); // SIGKILL, mid-study
    let next = steps(&seen.windows).len() as u64;
    assert!(next < 1201, "killed before the end");

    let second = ServerProcess::start(db).await;
    let mut client = connect(&second.url).await;
    let resumed = watch(&mut client, &name, next).await;
    assert!(resumed.status.is_none() && resumed.error.is_none(), "{:?} {:?}", resumed.status, resumed.error);
    let snapshot = resumed.snapshot.as_ref().unwrap();
    assert!(snapshot.steps_done >= next, "what was streamed had been stored");
    assert!(resumed.summary.is_some());
    seen.windows.extend(resumed.windows);
    let engine = direct(study);
    assert_eq!(steps(&seen.windows), steps(&engine.0), "every step once, in order, unchanged");
    let done = get(&mut client, &name).await;
    assert_eq!((done.state, done.attempts, done.steps_done), (State::Succeeded as i32, 2, 1201));
    (second, client, name, engine)
}

#[tokio::test]
async fn a_killed_server_reruns_its_study_and_a_resumed_watch_has_no_gap_or_duplicate() {
    let _turn = heavy().await;
    let dir = tempfile::tempdir().unwrap();
    let (_server, mut client, name, engine) = kill_mid_study(&dir.path().join("rmuq.db"), &long(7), 200).await;
    assert_identical_to_direct(&mut client, &name, &engine).await;
}

/// The Panda of examples/ (7 joints, gravity, the PD law with gravity
/// compensation) with its URDF inline, as the CLI sends it: sized to run
/// for seconds on one thread, so that it is killed mid-study.
fn panda(seed: u64) -> String {
    let urdf = include_str!("../../../examples/robots/panda.urdf");
    format!(
        r#"
name = "panda"
samples = 60
seed = {seed}
window_steps = 20
[mechanism]
kind = "urdf"
urdf_text = '''{urdf}'''
[task]
q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]
q_end = [0.6, 0.2, -0.4, -1.6, 0.3, 1.9, 0.4]
controller = "pd_gravity"
kp = [50, 50, 30, 15, 3, 3, 1]
kd = [6, 6, 3, 1.5, 0.3, 0.3, 0.1]
[uncertainty]
model = "compare"
[uncertainty.calibration]
samples = 60
"#
    )
}

#[tokio::test]
async fn a_killed_server_reruns_a_urdf_study_to_the_same_bytes() {
    let _turn = heavy().await;
    let dir = tempfile::tempdir().unwrap();
    let study = panda(3);
    let plan = rmuq::validate(&rmuq::Study::from_toml(&study).unwrap(), &rmuq::Limits::default()).unwrap();
    assert_eq!(
        plan.metrics.len(),
        2 + 7 + 6,
        "e_q, e_x, one q_i per joint, the tracking, deviation and torque metrics"
    );
    let (_server, mut client, name, engine) = kill_mid_study(&dir.path().join("rmuq.db"), &study, 100).await;
    let replay = watch(&mut client, &name, 0).await;
    assert_eq!(
        csv_of(&plan.metrics, &replay.windows),
        csv_of(&plan.metrics, &engine.0),
        "byte-identical statistics of every joint"
    );
}

#[tokio::test]
async fn sigterm_stops_within_seconds_and_leaves_the_study_for_rerun() {
    let _turn = heavy().await;
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("rmuq.db");
    let study = long(8);
    let first = ServerProcess::start(&db).await;
    let mut client = connect(&first.url).await;
    let created = create(&mut client, "ann", &study).await;
    let (mut watched, mut stream) = watch_some(&mut client, &created.name, 100).await;
    let stopped = tokio::spawn(first.stop("-TERM"));
    let ended = loop {
        match stream.message().await {
            Ok(Some(message)) => record(&mut watched, message.event.unwrap()),
            Ok(None) => panic!("the stream ended without a status"),
            Err(status) => break status,
        }
    };
    assert_eq!(ended.code(), Code::Unavailable, "{}", ended.message());
    let (exit, took) = stopped.await.unwrap();
    assert!(exit.success(), "{exit:?}");
    assert!(took < Duration::from_secs(4), "stopped in {took:?}, within the grace period");

    let second = ServerProcess::start(&db).await;
    let mut client = connect(&second.url).await;
    let resumed = watch(&mut client, &created.name, steps(&watched.windows).len() as u64).await;
    watched.windows.extend(resumed.windows);
    let engine = direct(&study);
    assert_eq!(steps(&watched.windows), steps(&engine.0), "every step once, in order, unchanged");
    let done = get(&mut client, &created.name).await;
    assert_eq!((done.state, done.attempts), (State::Succeeded as i32, 2));
    assert_identical_to_direct(&mut client, &created.name, &engine).await;
    let (exit, took) = second.stop("-INT").await;
    assert!(exit.success() && took < Duration::from_secs(4), "SIGINT stops it cleanly too ({exit:?}, {took:?})");
}

#[tokio::test]
async fn a_rerun_that_would_change_a_streamed_step_fails_instead() {
    // Its two servers run in this process: it takes its turn beside the
    // other restart tests' child servers rather than share the cores.
    let _turn = heavy().await;
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("rmuq.db");
    let mut config = config_in(dir.path());
    config.threads = 1;
    store_tokens(&db).await;
    let first = rmuq_server::start(config.clone()).await.unwrap();
    let mut client = connect(&format!("http://{}", first.tcp_addr().unwrap())).await;
    let created = create(&mut client, "ann", &long(10)).await;
    let (_, stream) = watch_some(&mut client, &created.name, 40).await;
    first.shutdown().await;
    drop((stream, client));

    // Damage the stored first window, as a bug or a changed engine would.
    let pool = sqlx::SqlitePool::connect(&format!("sqlite:{}", db.display())).await.unwrap();
    let id: i64 = created.name.trim_start_matches("studies/").parse().unwrap();
    let body: Vec<u8> = sqlx::query_scalar("SELECT body FROM windows WHERE study_id = ?1 AND first_step = 0")
        .bind(id)
        .fetch_one(&pool)
        .await
        .unwrap();
    let mut window = <v1::Window as prost::Message>::decode(body.as_slice()).unwrap();
    window.steps[3].series[1].stats.as_mut().unwrap().metrics[0].mean += 1e-9;
    sqlx::query("UPDATE windows SET body = ?2 WHERE study_id = ?1 AND first_step = 0")
        .bind(id)
        .bind(prost::Message::encode_to_vec(&window))
        .execute(&pool)
        .await
        .unwrap();
    pool.close().await;

    let second = rmuq_server::start(config).await.unwrap();
    let mut client = connect(&format!("http://{}", second.tcp_addr().unwrap())).await;
    let failed = wait_for(&mut client, &created.name, State::Failed).await;
    let error = tonic_types::pb::Status::clone(failed.error.as_ref().unwrap());
    assert_eq!(
        rmuq_proto::error::reason_of(&rmuq_proto::error::from_rpc(&error)).as_deref(),
        Some(rmuq_proto::error::reason::ENGINE_FAILED),
        "{}",
        error.message
    );
    assert!(failed.steps_done < failed.total_steps, "nothing was added after the mismatch");
    let watched = watch(&mut client, &created.name, 0).await;
    assert_eq!(watched.error.as_ref().map(|e| e.code), Some(Code::Internal as i32));
    second.shutdown().await;
}

#[tokio::test]
async fn a_config_file_sets_json_logs_that_name_the_study() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("server.toml");
    let db = dir.path().join("data/rmuq.db");
    let socket = dir.path().join("rmuq.sock");
    let text = format!(
        "socket = {socket:?}\nlisten = \"127.0.0.1:0\"\ndb = {db:?}\nlog_format = \"json\"\n[limits]\nmax_samples = 50\n"
    );
    std::fs::write(&config, text).unwrap();
    store_tokens(&db).await;
    let log = std::fs::File::create(dir.path().join("log")).unwrap();
    let mut command = Command::new(env!("CARGO_BIN_EXE_rmuq-server"));
    command.arg("--config").arg(&config).env("RUST_LOG", "info").stderr(log);
    let server = ServerProcess::spawn(&mut command);
    let mut client = connect(&server.url).await;
    let refused = client.create_study(create_request("samples = 51")).await.unwrap_err();
    assert_eq!(rmuq_proto::error::field_errors(&refused)[0].field, "samples", "the file's limit applies");
    let created = create(&mut client, "ann", SMALL).await;
    wait_for(&mut client, &created.name, State::Succeeded).await;
    drop(client);
    let (exit, _) = server.stop("-TERM").await;
    assert!(exit.success());
    assert!(db.is_file(), "the database is where the file says");

    let id: u64 = created.name.trim_start_matches("studies/").parse().unwrap();
    let log = std::fs::read_to_string(dir.path().join("log")).unwrap();
    let lines: Vec<serde_json::Value> =
        log.lines().map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}"))).collect();
    let about_study =
        |l: &&serde_json::Value| l["span"]["study"].as_u64() == Some(id) || l["fields"]["study"].as_u64() == Some(id);
    let messages: Vec<&str> =
        lines.iter().filter(about_study).filter_map(|l| l["fields"]["message"].as_str()).collect();
    for want in ["queued", "running", "succeeded"] {
        assert!(messages.contains(&want), "{want:?} logged with study={id}: {messages:?}");
    }
}

#[tokio::test]
async fn the_binary_logs_plain_text_to_a_file_refuses_overflowing_periods_and_a_second_server() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("rmuq.db");
    let log_path = dir.path().join("log");
    let log = std::fs::File::create(&log_path).unwrap();
    let mut command = Command::new(env!("CARGO_BIN_EXE_rmuq-server"));
    command.args(["--listen", "127.0.0.1:0", "--threads", "1", "--db"]).arg(&db).env("RUST_LOG", "info").stderr(log);
    let server = ServerProcess::spawn(&mut command);

    // A second server on the same file stops at once, naming it.
    let second = Command::new(env!("CARGO_BIN_EXE_rmuq-server"))
        .args(["--listen", "127.0.0.1:0", "--db"])
        .arg(&db)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(1), "{said}");
    assert!(said.contains(&db.display().to_string()) && said.contains("another rmuq server"), "{said}");

    let (exit, _) = server.stop("-TERM").await;
    assert!(exit.success());
    let text = std::fs::read_to_string(&log_path).unwrap();
    assert!(text.contains("serving rmuq.v1.Studies"), "{text}");
    assert!(!text.contains('\u{1b}'), "no terminal colour codes in a log file: {text:?}");

    for flag in ["--shutdown-grace=1e20", "--shutdown-grace=-1", "--store-retry-for=inf", "--store-retry-for=1e300"] {
        let refused = Command::new(env!("CARGO_BIN_EXE_rmuq-server")).arg(flag).arg("--db").arg(&db).output().unwrap();
        let said = String::from_utf8_lossy(&refused.stderr);
        let name = flag.split('=').next().unwrap();
        assert_eq!(refused.status.code(), Some(2), "{flag}: {said}");
        assert!(said.contains(&format!("{name} must be a number of seconds in 0 ..= 31536000")), "{flag}: {said}");
    }
}
