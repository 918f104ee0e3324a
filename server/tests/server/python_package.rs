//! The Python package's own suite (python/tests, pytest): the package is
//! built by maturin and installed into a virtual environment under target/
//! first (`tests/support/python.rs`), then pytest runs against it with this
//! crate's `rmuq-server` binary for the tests that need a server, which
//! start and stop it themselves. Any failing step fails this test, with its
//! output.

use crate::python;

#[test]
fn the_python_package_suite_passes() {
    let python = python::package();
    let root = python::workspace_root();
    let output = python
        .command()
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root.join("python/tests"))
        .env("RMUQ_SERVER_BIN", env!("CARGO_BIN_EXE_rmuq-server"))
        .current_dir(&root)
        .output()
        .expect("pytest runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "pytest failed ({}):\n--- stdout\n{stdout}\n--- stderr\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    // pytest exits 0 only when it ran tests and all passed; say how many.
    println!("{}", stdout.lines().last().unwrap_or_default());
}
