//! A Python client (grpcio, stubs generated from proto/ in the test) creates
//! a study over the Unix socket, watches it to its end and checks the
//! health service; the owner is the operating-system user of the script.

use std::ffi::OsStr;
use std::path::Path;

use crate::python;
use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_python_client_creates_watches_and_checks_health() {
    let python = tokio::task::spawn_blocking(python::python).await.unwrap();
    let server = TestServer::start(|_| {}).await;
    let proto = python::workspace_root().join("proto");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/watch_study.py");
    let address = format!("unix://{}", server.handle.socket().unwrap().display());
    let output = tokio::task::spawn_blocking(move || python.run(&script, &[proto.as_os_str(), OsStr::new(&address)]))
        .await
        .unwrap();
    let stdout = String::from_utf8(output.stdout).unwrap();
    let seen = stdout.lines().last().expect("the script reports");
    let seen: serde_json::Value = serde_json::from_str(seen).unwrap();

    assert_eq!(seen["first"], "snapshot");
    assert_eq!(seen["owner"], rmuq_server::os_user::name_of(rmuq_server::os_user::current_uid()));
    assert_eq!(seen["state"], "SUCCEEDED");
    let steps: Vec<u64> = seen["steps"].as_array().unwrap().iter().map(|s| s.as_u64().unwrap()).collect();
    assert_eq!(steps, (0..=100).collect::<Vec<u64>>(), "every step once, in order");
    assert_eq!(seen["summary_samples"], 8);

    // The same study from Rust gives the same final statistic, bit for bit.
    let mut client = server.client().await;
    let record = get(&mut client, seen["name"].as_str().unwrap()).await;
    let study = rmuq::Study::from(record.study.unwrap());
    let (_, direct) = direct(&study.to_toml());
    let want = direct.series.last().unwrap().final_e_x_mean.unwrap();
    assert_eq!(seen["final_e_x_mean"].as_f64().unwrap().to_bits(), want.to_bits());
    server.handle.shutdown().await;
}
