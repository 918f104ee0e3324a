//! Two local users on one server's socket: the kernel names each caller, so
//! one cannot cancel or delete the other's study, whatever `--owner` says.
//!
//! The second user is `rmuq-test-peer`, created here (`useradd --system`)
//! when missing; its commands run through `runuser`. Both need root (CI
//! runs as root); without it the test fails and says why, it never skips.

use std::os::unix::fs::PermissionsExt;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::Duration;

use crate::common::*;
use rmuq_server::os_user;

const PEER: &str = "rmuq-test-peer";

/// The second user, created if needed.
fn peer() -> &'static str {
    assert_eq!(
        os_user::current_uid(),
        0,
        "this test runs a second OS user's `rmuq` through runuser, which needs root; run it as root \
         (CI does) so that it can create {PEER} with useradd --system"
    );
    if os_user::uid_of(PEER).is_none() {
        let made = Command::new("useradd")
            .args(["--system", "--no-create-home", "--shell", "/usr/sbin/nologin", PEER])
            .output()
            .expect("useradd runs");
        // Another test process may have made it meanwhile.
        assert!(
            made.status.success() || os_user::uid_of(PEER).is_some(),
            "cannot create the second user {PEER}: {}",
            String::from_utf8_lossy(&made.stderr)
        );
    }
    PEER
}

struct Local {
    runtime: tokio::runtime::Runtime,
    server: Option<rmuq_server::ServerHandle>,
    address: String,
    /// A copy of `rmuq` that the second user may run.
    rmuq: PathBuf,
    dir: tempfile::TempDir,
}

impl Local {
    /// A server whose socket any local user may connect to (mode 0666, in a
    /// directory of mode 0755).
    fn start() -> Local {
        let dir = tempfile::tempdir().unwrap();
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
        let rmuq = dir.path().join("rmuq");
        std::fs::copy(env!("CARGO_BIN_EXE_rmuq"), &rmuq).unwrap();
        std::fs::set_permissions(&rmuq, std::fs::Permissions::from_mode(0o755)).unwrap();
        let socket = dir.path().join("rmuq.sock");
        let config = rmuq_server::Config {
            socket: Some(socket.clone()),
            socket_mode: 0o666,
            listen: None,
            db: dir.path().join("server.db"),
            threads: 1,
            max_running: 1,
            shutdown_grace: Duration::from_secs(2),
            ..rmuq_server::Config::default()
        };
        let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
        let server = runtime.block_on(rmuq_server::start(config)).unwrap();
        Local { runtime, server: Some(server), address: format!("unix://{}", socket.display()), rmuq, dir }
    }

    fn file(&self, name: &str, text: &str) -> PathBuf {
        let path = study(self.dir.path(), name, text);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
        path
    }

    /// `rmuq` as this process's user (root).
    fn as_me(&self, args: &[&str]) -> Output {
        rmuq().arg("--server").arg(&self.address).args(args).output().unwrap()
    }

    /// `rmuq` as `user`.
    fn as_user(&self, user: &str, args: &[&str]) -> Output {
        let mut command = Command::new("runuser");
        command.args(["-u", user, "--"]).arg(&self.rmuq).arg("--server").arg(&self.address).args(args);
        for name in ["RMUQ_SERVER", "RMUQ_OWNER", "RMUQ_TOKEN", "RMUQ_TOKEN_FILE"] {
            command.env_remove(name);
        }
        command.current_dir(self.dir.path()).output().unwrap()
    }
}

impl Drop for Local {
    fn drop(&mut self) {
        if let Some(server) = self.server.take() {
            self.runtime.block_on(server.shutdown());
        }
    }
}

fn id_of(o: &Output) -> String {
    ok(o);
    stdout(o).trim().to_string()
}

fn refused(o: &Output, says: &str) {
    assert_eq!(o.status.code(), Some(4), "refused: {}\n{}", stdout(o), stderr(o));
    assert!(stderr(o).contains(says), "{says:?} in {}", stderr(o));
}

fn owner_of(local: &Local, id: &str) -> String {
    let status = stdout(&local.as_me(&["status", id]));
    status.lines().find_map(|l| l.trim().strip_prefix("owner: ").map(str::to_string)).unwrap()
}

#[test]
fn one_local_user_cannot_cancel_or_delete_anothers_study() {
    let peer = peer();
    let me = os_user::name_of(os_user::current_uid());
    let local = Local::start();
    let long = local.file(
        "long.toml",
        "samples = 400\n[uncertainty]\nmodel = \"compare\"\n[uncertainty.calibration]\nsamples = 400\n",
    );
    let tiny = local.file("tiny.toml", TINY_COMPARE);

    let mine = id_of(&local.as_me(&["submit", long.to_str().unwrap()]));
    assert_eq!(owner_of(&local, &mine), me);
    let theirs = id_of(&local.as_user(peer, &["submit", tiny.to_str().unwrap()]));
    assert_eq!(owner_of(&local, &theirs), peer, "the kernel names the second user");

    // The second user may neither cancel nor delete my study, nor pose as me.
    let rule = |verb: &str| format!("only the owner ({me}) or an admin may {verb} studies/{mine}");
    refused(&local.as_user(peer, &["cancel", &mine]), &rule("cancel"));
    refused(&local.as_user(peer, &["delete", &mine]), &rule("delete"));
    refused(&local.as_user(peer, &["--owner", &me, "cancel", &mine]), "OWNER_MISMATCH");
    let status = stdout(&local.as_me(&["status", &mine]));
    assert!(!status.contains("state: cancelled"), "my study is untouched:\n{status}");

    // Each may cancel their own; root, an admin, may cancel anyone's.
    let o = local.as_user(peer, &["cancel", &theirs]);
    ok(&o);
    assert_eq!(stdout(&o).trim(), format!("{theirs}: cancelled"));
    ok(&local.as_me(&["cancel", &mine]));
    ok(&local.as_user(peer, &["delete", &theirs]));
    refused(&local.as_user(peer, &["delete", &mine]), &rule("delete"));
    ok(&local.as_me(&["delete", &mine]));
}
