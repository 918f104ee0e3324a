//! Helpers shared by the command-line tests: tiny studies, running the
//! `rmuq` binary, and checking the files it writes.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub use crate::fixtures::{INJECTED_PANIC, LOSSY, all_lost};

/// A compare study small enough to finish in well under a second: 60 steps,
/// a few samples, a calibrated schedule.
pub const TINY_COMPARE: &str = r#"
name = "tiny-compare"
samples = 6
seed = 5
window_steps = 10

[task]
t_end = 0.3
dt = 0.005

[uncertainty]
model = "compare"

[uncertainty.calibration]
samples = 6
"#;

/// Steps reported by [`TINY_COMPARE`] (K + 1).
pub const TINY_STEPS: usize = 61;

/// Writes `text` as a study file in `dir`.
pub fn study(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The `rmuq` binary with no server settings inherited from the environment.
pub fn rmuq() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rmuq"));
    for name in ["RMUQ_SERVER", "RMUQ_OWNER", "RMUQ_DATA_DIR", "RMUQ_TOKEN", "RMUQ_TOKEN_FILE", "RMUQ_TLS_CA"] {
        cmd.env_remove(name);
    }
    cmd
}

/// Runs `rmuq args...`, returning its output.
pub fn run(args: &[&str]) -> Output {
    rmuq().args(args).output().unwrap()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts success, showing the output otherwise.
pub fn ok(o: &Output) {
    assert!(o.status.success(), "status {:?}\nstdout:\n{}\nstderr:\n{}", o.status, stdout(o), stderr(o));
}

/// Width and height of a PNG file, from its IHDR chunk.
pub fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", path.display());
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

/// Width and height of an SVG file, from its root element, after checking it is one closed document.
pub fn svg_size(path: &Path) -> (u32, u32) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.starts_with("<svg "), "{} is not an SVG", path.display());
    assert!(text.trim_end().ends_with("</svg>"), "{} is not closed", path.display());
    let attr = |name: &str| -> u32 {
        let start = text.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        text[start..].split('"').next().unwrap().parse().unwrap()
    };
    (attr("width"), attr("height"))
}

/// A loopback port with nothing listening on it.
pub fn closed_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.local_addr().unwrap().port()
}
pub mod server;
