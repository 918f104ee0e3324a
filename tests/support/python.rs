//! Python for Rust tests: finds `python3`, makes sure the pinned packages of
//! `python/requirements.txt` are importable, and runs scripts with them;
//! [`package`] also builds and installs the `rmuq` package into a virtual
//! environment under target/, as a user's `pip install ./python` would
//! ([`venv`] is that environment with the pinned packages only).
//!
//! Packages already installed (as `.ci/run` does) are used as they are;
//! otherwise they are installed once from PyPI with
//! `python3 -m pip install --target <workspace>/target/python-deps`, so a
//! test never changes the system's Python. Shared by the server's and the
//! client's tests through `#[path = ".../tests/support/python.rs"] mod python;`.

#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// A Python interpreter with the pinned packages on its path.
#[derive(Clone, Debug)]
pub struct Python {
    pub exe: PathBuf,
    /// `PYTHONPATH` entries, first wins.
    pub path: Vec<PathBuf>,
}

/// The workspace root: the first ancestor of this crate with `python/requirements.txt`.
pub fn workspace_root() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.ancestors()
        .find(|d| d.join("python/requirements.txt").is_file())
        .expect("python/requirements.txt above the crate")
        .to_path_buf()
}

pub fn requirements() -> PathBuf {
    workspace_root().join("python/requirements.txt")
}

/// Where missing packages are installed.
pub fn deps_dir() -> PathBuf {
    workspace_root().join("target/python-deps")
}

/// The interpreter, with every pinned package importable (installed on first use).
pub fn python() -> Python {
    static READY: OnceLock<Result<Python, String>> = OnceLock::new();
    READY.get_or_init(prepare).clone().unwrap_or_else(|e| panic!("{e}"))
}

fn prepare() -> Result<Python, String> {
    let exe = find_python3()?;
    let python = Python { exe, path: vec![deps_dir()] };
    if python.has_pins()? {
        return Ok(python);
    }
    install(&python)?;
    match python.has_pins()? {
        true => Ok(python),
        false => Err(format!("installed {} but the pinned versions still do not import", requirements().display())),
    }
}

fn find_python3() -> Result<PathBuf, String> {
    let candidates = std::env::var_os("PYTHON3").map(PathBuf::from).into_iter().chain([PathBuf::from("python3")]);
    for exe in candidates {
        if Command::new(&exe).arg("--version").output().is_ok_and(|o| o.status.success()) {
            return Ok(exe);
        }
    }
    Err("these tests need python3 (on PATH, or named by $PYTHON3)".into())
}

/// Checks every `name==version` line of the requirements against what imports.
const CHECK: &str = r##"
import sys, importlib.metadata as md
bad = []
for line in open(sys.argv[1]):
    line = line.split("#")[0].strip()
    if not line:
        continue
    name, _, want = line.partition("==")
    try:
        have = md.version(name.strip())
    except md.PackageNotFoundError:
        have = None
    if have != want.strip():
        bad.append(f"{name.strip()}: want {want.strip()}, have {have}")
import grpc, grpc_tools.protoc, grpc_health.v1.health_pb2, google.protobuf
print("; ".join(bad))
sys.exit(1 if bad else 0)
"##;

impl Python {
    /// `python3` with this path, ready for arguments.
    pub fn command(&self) -> Command {
        let mut command = Command::new(&self.exe);
        let mut path: Vec<PathBuf> = self.path.clone();
        if let Some(existing) = std::env::var_os("PYTHONPATH") {
            path.extend(std::env::split_paths(&existing));
        }
        command.env("PYTHONPATH", std::env::join_paths(path).expect("PYTHONPATH entries are valid"));
        command.env("PYTHONDONTWRITEBYTECODE", "1");
        command
    }

    /// The same interpreter with `dir` first on its path.
    pub fn with_path(&self, dir: impl Into<PathBuf>) -> Python {
        let mut python = self.clone();
        python.path.insert(0, dir.into());
        python
    }

    /// Runs `script` with `args`; panics with its output unless it exits 0.
    pub fn run(&self, script: &Path, args: &[&OsStr]) -> Output {
        let output = self.command().arg(script).args(args).output().expect("python3 runs");
        if !output.status.success() {
            panic!(
                "{} failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
                script.display(),
                output.status,
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            );
        }
        output
    }

    fn has_pins(&self) -> Result<bool, String> {
        let output = self
            .command()
            .args(["-c", CHECK])
            .arg(requirements())
            .output()
            .map_err(|e| format!("running python3: {e}"))?;
        Ok(output.status.success())
    }
}

/// Installs the requirements into a fresh directory and moves it into place,
/// so that a concurrent test never sees a half-installed tree.
fn install(python: &Python) -> Result<(), String> {
    let target = deps_dir();
    let staging = target.with_file_name(format!("python-deps.{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    let output = Command::new(&python.exe)
        .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-input", "--target"])
        .arg(&staging)
        .arg("-r")
        .arg(requirements())
        .output()
        .map_err(|e| format!("running pip: {e}"))?;
    if !output.status.success() {
        let _ = std::fs::remove_dir_all(&staging);
        return Err(format!(
            "pip could not install {} from PyPI:\n{}",
            requirements().display(),
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    if python.has_pins().unwrap_or(false) {
        // Another test process finished first.
        let _ = std::fs::remove_dir_all(&staging);
        return Ok(());
    }
    let _ = std::fs::remove_dir_all(&target);
    std::fs::rename(&staging, &target).map_err(|e| format!("moving {} into place: {e}", staging.display()))
}

/// Where the package's virtual environment lives.
pub fn venv_dir() -> PathBuf {
    workspace_root().join("target/python-venv")
}

/// A virtual environment with the pinned packages and the `rmuq` package
/// itself, built from `python/` by maturin as `pip install ./python` builds
/// it (made once per test process; pip reinstalls the package every time, so
/// a test never runs an extension older than the sources).
pub fn package() -> Python {
    static READY: OnceLock<Result<Python, String>> = OnceLock::new();
    READY.get_or_init(install_package).clone().unwrap_or_else(|e| panic!("{e}"))
}

/// The virtual environment with the pinned packages only, without the
/// `rmuq` package (for tests that drive other programs from Python, such
/// as the dashboard's browser tests): made once per test process.
pub fn venv() -> Python {
    ready_venv().unwrap_or_else(|e| panic!("{e}"))
}

fn ready_venv() -> Result<Python, String> {
    static READY: OnceLock<Result<Python, String>> = OnceLock::new();
    READY.get_or_init(make_venv).clone()
}

fn pip(exe: &Path) -> Command {
    let mut c = Command::new(exe);
    c.args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-input"]);
    c
}

fn make_venv() -> Result<Python, String> {
    let system = find_python3()?;
    let venv = venv_dir();
    let exe = venv.join("bin/python");
    if !exe.is_file() {
        step(Command::new(&system).args(["-m", "venv"]).arg(&venv), "creating the virtual environment")?;
    }
    step(pip(&exe).args(["--only-binary=:all:", "-r"]).arg(requirements()), "installing python/requirements.txt")?;
    Ok(Python { exe, path: Vec::new() })
}

fn install_package() -> Result<Python, String> {
    let Python { exe, .. } = ready_venv()?;
    let venv = venv_dir();
    // The build tools come from the pins just installed (no isolated build
    // environment to download, maturin found on the venv's PATH), and the
    // build shares the workspace's target directory and profile, whose
    // compiled dependencies it reuses (the cargo that runs this test holds
    // no lock on it while tests run; python/workspace-hack gives the
    // package alone the workspace's features). Incremental compilation is
    // left as the caller's cargo has it: a different setting would compile
    // the core again.
    let mut path = vec![venv.join("bin")];
    path.extend(std::env::var_os("PATH").map(|p| std::env::split_paths(&p).collect::<Vec<_>>()).unwrap_or_default());
    let mut build = pip(&exe);
    // What cargo tells this test process about its own package (its
    // manifest directory above all) must not reach the build's cargo: build
    // scripts that track such a variable (ring's does) would run again, and
    // with them everything above them, here and in the next `cargo test`.
    for (name, _) in std::env::vars_os() {
        if name.to_str().is_some_and(is_cargo_test_variable) {
            build.env_remove(name);
        }
    }
    step(
        build
            .args(["--no-build-isolation", "--no-deps", "--force-reinstall"])
            .arg(workspace_root().join("python"))
            .env("PATH", std::env::join_paths(path).map_err(|e| e.to_string())?)
            .env("MATURIN_PEP517_ARGS", "--profile dev")
            .env("CARGO_TARGET_DIR", workspace_root().join("target")),
        "building and installing the rmuq package (pip install ./python)",
    )?;
    Ok(Python { exe, path: Vec::new() })
}

/// The variables cargo sets for the test binaries it runs (the cargo
/// book's "Environment variables Cargo sets for crates"), as opposed to
/// the caller's own settings (`CARGO_HOME`, `CARGO_INCREMENTAL`, ...).
fn is_cargo_test_variable(name: &str) -> bool {
    const SET_FOR_CRATES: [&str; 8] = [
        "CARGO_MANIFEST_DIR",
        "CARGO_MANIFEST_PATH",
        "CARGO_MANIFEST_LINKS",
        "CARGO_CRATE_NAME",
        "CARGO_BIN_NAME",
        "CARGO_PRIMARY_PACKAGE",
        "CARGO_TARGET_TMPDIR",
        "CARGO_RUSTC_CURRENT_DIR",
    ];
    SET_FOR_CRATES.contains(&name) || name.starts_with("CARGO_PKG_") || name.starts_with("CARGO_BIN_EXE_")
}

fn step(command: &mut Command, what: &str) -> Result<(), String> {
    let output = command.output().map_err(|e| format!("{what}: {e}"))?;
    if output.status.success() {
        return Ok(());
    }
    Err(format!(
        "{what} failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    ))
}
