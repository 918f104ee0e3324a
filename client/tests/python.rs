//! The Python package (`python/rmuq`) and the optimisation example against
//! a test server, with the pinned packages from `tests/support/python.rs`.

#[path = "../../tests/support/python.rs"]
mod python;

mod common;

use std::ffi::OsStr;

use common::server::TestServer;
use common::*;

/// A study that uses every kind of field the dict conversion handles, so
/// that a field lost on the way changes the numbers.
const RICH: &str = r#"
name = "python-rich"
samples = 5
seed = 17
window_steps = 7

[mechanism]
kind = "prrr3"
[mechanism.parameters]
l1 = [0.5, 0.51, 0.5]
m_p = 1.6

[task]
z0 = [0.3, 0.3, 0.0, 0.05]
z_end = [0.35, 0.36, 0.0, 0.05]
t_end = 0.25
dt = 0.005
trajectory = "quintic"
duration = 0.2
kp = [15, 16, 15, 14]
kd = 4

[uncertainty]
model = "compare"
[uncertainty.parametric]
resample = "once_per_sample"
[uncertainty.parametric.std]
m_p = 0.1
[uncertainty.random_matrix]
ensemble = "mean_matched"
sigma_m = [[0.0, 0.05], [0.1, 0.2]]
sigma_c = 0.3
sigma_e = "calibrated"
[uncertainty.calibration]
samples = 5
sigma_max = 0.8
"#;

fn package() -> python::Python {
    python::python().with_path(python::workspace_root().join("python"))
}

#[test]
fn python_run_returns_the_same_statistics_as_a_local_run() {
    let server = TestServer::start();
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "rich.toml", RICH);
    let out = dir.path().join("local");
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q", "--no-figures"]));
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/run_study.py");
    let o =
        package().run(&script, &[OsStr::new(&server.address), study.as_os_str(), out.join("stats.csv").as_os_str()]);
    // Three series, 51 steps, six metrics, seven statistics.
    assert_eq!(stdout(&o).trim(), format!("checked {} statistics", 3 * 51 * 6 * 7));
}

#[test]
fn the_optimisation_example_improves_its_objective() {
    let server = TestServer::start();
    let script = python::workspace_root().join("examples/optimise_gains.py");
    let args = ["--server", &server.address, "--iterations", "3", "--samples", "4", "--t-end", "1.0", "--json"];
    let args: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
    let o = package().run(&script, &args);
    let text = stdout(&o);
    let outcome: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    let history: Vec<f64> = outcome["objective"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(history.len(), 4, "the start and three iterations:\n{text}");
    assert!(history.windows(2).all(|w| w[1] <= w[0]), "the objective never gets worse: {history:?}");
    assert!(history[3] < history[0], "the search improves on the start: {history:?}");
    let (kp, kd) = (outcome["kp"].as_f64().unwrap(), outcome["kd"].as_f64().unwrap());
    assert!((kp, kd) != (5.0, 2.0), "the gains moved");
}
