//! The Python package (built and installed by `tests/support/python.rs`)
//! against the command line: a server run and an in-process run of a study
//! file give the statistics of `rmuq run --local`, to the last bit. The
//! package's own suite is python/tests (run by rmuq-server's tests).

use std::ffi::OsStr;

use crate::common::server::TestServer;
use crate::common::*;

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

#[test]
fn python_run_returns_the_same_statistics_as_a_local_run() {
    let server = TestServer::start();
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "rich.toml", RICH);
    let out = dir.path().join("local");
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q", "--no-figures"]));
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/run_study.py");
    let o = crate::python::package()
        .run(&script, &[OsStr::new(&server.address), study.as_os_str(), out.join("stats.csv").as_os_str()]);
    // Three series, 51 steps, twelve metrics, seven statistics.
    assert_eq!(stdout(&o).trim(), format!("checked {} statistics", 3 * 51 * 12 * 7));
}

/// `cargo tree`'s `package|features` lines for `args`, without repeats.
fn feature_lines(args: &[&str]) -> std::collections::BTreeSet<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = std::process::Command::new(cargo)
        .args(["tree", "--offline", "--prefix", "none", "-f", "{p}|{f}"])
        .args(args)
        .current_dir(crate::python::workspace_root())
        .output()
        .expect("cargo tree runs");
    assert!(output.status.success(), "cargo tree {args:?}: {}", String::from_utf8_lossy(&output.stderr));
    stdout(&output).lines().map(|l| l.replace(" (*)", "").replace(" (proc-macro)", "")).collect()
}

/// python/workspace-hack keeps maturin's build of the extension alone on
/// the features the workspace's test build gives every crate it shares, so
/// that it compiles none of them again: every crate of the package's own
/// tree, with its features, is one the workspace builds.
#[test]
fn the_python_package_alone_resolves_the_workspaces_features() {
    let workspace = feature_lines(&["--workspace", "-e", "normal,build,dev"]);
    let alone = feature_lines(&["-p", "rmuq-python", "-e", "normal,build"]);
    let differ: Vec<&String> = alone.difference(&workspace).collect();
    assert!(
        differ.is_empty(),
        "add these crates, with the workspace's features, to python/workspace-hack/Cargo.toml: {differ:#?}"
    );
    let target = feature_lines(&["--workspace", "-e", "normal,dev,no-proc-macro"]);
    let alone = feature_lines(&["-p", "rmuq-python", "-e", "normal,no-proc-macro"]);
    let differ: Vec<&String> = alone.difference(&target).collect();
    assert!(differ.is_empty(), "as above, under [dependencies]: {differ:#?}");
}
