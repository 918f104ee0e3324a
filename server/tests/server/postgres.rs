//! A throwaway PostgreSQL server for the tests, from the system's own
//! binaries (Debian's `postgresql` package: `/usr/lib/postgresql/*/bin`).
//!
//! Each cluster lives in a temporary directory and listens only on a Unix
//! socket there (no TCP port to collide with), with `trust` authentication,
//! which is safe because only the directory's owner can reach the socket.
//! PostgreSQL refuses to run as root, so as root the cluster is made and
//! run by the `postgres` user through `runuser`. A machine without the
//! binaries fails the tests that need them, loudly: `.ci/run` installs them.

use std::path::{Path, PathBuf};
use std::process::Command;

pub struct Cluster {
    dir: tempfile::TempDir,
    bin: PathBuf,
    /// The database URL, for `--db`.
    pub url: String,
}

/// The newest installed PostgreSQL's `bin` directory.
fn binaries() -> PathBuf {
    let mut found: Vec<PathBuf> = std::fs::read_dir("/usr/lib/postgresql")
        .map(|dirs| dirs.flatten().map(|d| d.path().join("bin")).filter(|b| b.join("initdb").exists()).collect())
        .unwrap_or_default();
    found.sort_by_key(|p| p.parent().and_then(|v| v.file_name()?.to_str()?.parse::<u32>().ok()));
    found.pop().expect(
        "PostgreSQL is not installed (no /usr/lib/postgresql/*/bin/initdb): \
         `apt-get install postgresql` (.ci/run does it)",
    )
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

/// `program`, to run as the `postgres` user when this process is root.
fn command(program: &Path) -> Command {
    if is_root() {
        let mut c = Command::new("runuser");
        c.args(["-u", "postgres", "--"]).arg(program);
        c
    } else {
        Command::new(program)
    }
}

/// Runs `program args…` to success. The server's own output goes to a log
/// file (`-l`), never to a pipe held open here.
fn run(program: &Path, args: &[&str]) {
    let out = command(program).args(args).output().unwrap_or_else(|e| panic!("{}: {e}", program.display()));
    assert!(
        out.status.success(),
        "{} {args:?} failed: {}{}",
        program.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The server's settings: only the Unix socket in `socket_dir`, no TCP.
fn server_options(socket_dir: &str) -> String {
    format!("-c listen_addresses='' -k {socket_dir} -c fsync=off -c max_connections=40")
}

impl Cluster {
    /// A fresh, running cluster with an empty database `rmuq`.
    pub fn start() -> Cluster {
        let bin = binaries();
        let dir = tempfile::Builder::new().prefix("rmuq-pg").tempdir().unwrap();
        if is_root() {
            let chown = Command::new("chown").args(["postgres:postgres"]).arg(dir.path()).status().unwrap();
            assert!(chown.success(), "chown of the cluster's directory to postgres failed");
        }
        let data = dir.path().join("data");
        let socket = dir.path().to_str().unwrap().to_owned();
        run(
            &bin.join("initdb"),
            &["-D", data.to_str().unwrap(), "-U", "rmuq", "--auth=trust", "-E", "UTF8", "--no-sync"],
        );
        let options = server_options(&socket);
        let log = dir.path().join("server.log");
        run(
            &bin.join("pg_ctl"),
            &["-D", data.to_str().unwrap(), "-l", log.to_str().unwrap(), "-o", &options, "-w", "start"],
        );
        run(&bin.join("createdb"), &["-h", &socket, "-U", "rmuq", "rmuq"]);
        let url = format!("postgres://rmuq@localhost/rmuq?host={socket}");
        Cluster { dir, bin, url }
    }

    /// Stops the server at once (the way a crash or a kill does) and starts it again.
    pub fn restart(&self) {
        let data = self.dir.path().join("data");
        let log = self.dir.path().join("server.log");
        let (data, log) = (data.to_str().unwrap(), log.to_str().unwrap());
        run(&self.bin.join("pg_ctl"), &["-D", data, "-l", log, "-m", "immediate", "-w", "restart"]);
    }

    /// Stops the server at once, keeps it down for `down`, and starts it
    /// again: long enough that every client meets the outage.
    pub fn outage(&self, down: std::time::Duration) {
        let data = self.dir.path().join("data");
        let log = self.dir.path().join("server.log");
        let (data, log) = (data.to_str().unwrap(), log.to_str().unwrap());
        run(&self.bin.join("pg_ctl"), &["-D", data, "-m", "immediate", "-w", "stop"]);
        std::thread::sleep(down);
        let options = server_options(self.dir.path().to_str().unwrap());
        run(&self.bin.join("pg_ctl"), &["-D", data, "-l", log, "-o", &options, "-w", "start"]);
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let data = self.dir.path().join("data");
        let stop = ["-D", data.to_str().unwrap(), "-m", "immediate", "stop"];
        let _ = command(&self.bin.join("pg_ctl")).args(stop).output();
    }
}
