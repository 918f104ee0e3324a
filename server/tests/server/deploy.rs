//! The operator's deployment files under `deploy/` (docs/deploy.md): the
//! shell scripts parse; their dry runs print the commands they promise and
//! no password; the PostgreSQL setup script makes a real cluster that its
//! role reaches with its password, and on it the Slurm worker script runs a
//! real rmuq-server and stops it cleanly on SIGTERM; the Kubernetes files
//! parse and agree with each other and with the server's flags; the systemd
//! unit passes `systemd-analyze verify`.
//!
//! Every tool these tests use (bash, PostgreSQL's programs, runuser as root,
//! python3 with PyYAML, systemd-analyze) is required: a missing one fails
//! the test that needs it, loudly. None is skipped.

use std::collections::BTreeSet;
use std::fs;
use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::python;

const SETUP: &str = "postgres/setup-postgres.sh";
const UNIT: &str = "postgres/rmuq-postgres.service";
const WORKERS: &str = "slurm/rmuq-workers.sbatch";
const KUBERNETES: [&str; 4] = [
    "kubernetes/secret.example.yaml",
    "kubernetes/deployment.yaml",
    "kubernetes/service.yaml",
    "kubernetes/kustomization.yaml",
];

/// A password with every character a URL reserves that matters here, and a
/// quote for SQL; `ENCODED` is how it is written in a URL.
const PASSWORD: &str = "pa:ss@w/rd'%";
const ENCODED: &str = "pa%3Ass%40w%2Frd%27%25";

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("the server crate sits in the workspace").to_path_buf()
}

fn deploy(file: &str) -> PathBuf {
    workspace().join("deploy").join(file)
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs `command` to its end; a program that cannot be started is a missing tool.
fn output(command: &mut Command, tool: &str) -> Output {
    command.output().unwrap_or_else(|e| panic!("cannot run {tool} ({e}): these tests need it installed"))
}

fn describe(out: &Output) -> String {
    format!("{}\n--- stdout\n{}\n--- stderr\n{}", out.status, text(&out.stdout), text(&out.stderr))
}

fn assert_no_password(what: &str, seen: &str) {
    for secret in [PASSWORD, ENCODED] {
        assert!(!seen.contains(secret), "{what} shows the password {secret:?}:\n{seen}");
    }
}

/// The newest installed PostgreSQL's `bin` directory, as the setup script picks it.
fn binaries() -> PathBuf {
    let mut found: Vec<(u32, PathBuf)> = fs::read_dir("/usr/lib/postgresql")
        .map(|dirs| {
            dirs.flatten()
                .filter_map(|d| {
                    let version = d.file_name().to_str()?.parse::<u32>().ok()?;
                    let bin = d.path().join("bin");
                    bin.join("initdb").exists().then_some((version, bin))
                })
                .collect()
        })
        .unwrap_or_default();
    found.sort();
    found.pop().map(|(_, bin)| bin).expect(
        "PostgreSQL is not installed (no /usr/lib/postgresql/*/bin/initdb): \
         `apt-get install postgresql` (.ci/run does it)",
    )
}

/// The long flags `rmuq-server --help` lists.
fn server_flags() -> BTreeSet<String> {
    let out = output(Command::new(env!("CARGO_BIN_EXE_rmuq-server")).arg("--help"), "rmuq-server");
    assert!(out.status.success(), "rmuq-server --help: {}", describe(&out));
    text(&out.stdout)
        .split(|c: char| c.is_whitespace() || matches!(c, ',' | '[' | ']'))
        .filter(|w| w.starts_with("--") && w.len() > 2)
        .map(|w| w.split('=').next().unwrap_or(w).to_owned())
        .collect()
}

fn assert_server_flags<'a>(what: &str, words: impl IntoIterator<Item = &'a str>) {
    let flags = server_flags();
    for word in words {
        let flag = word.split('=').next().unwrap_or(word);
        if flag.starts_with("--") {
            assert!(flags.contains(flag), "{what} passes {flag}, which rmuq-server does not have (it has {flags:?})");
        }
    }
}

// ---- shell scripts ----

/// Every file under deploy/ whose first line is a bash or sh shebang.
fn shell_scripts() -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut dirs = vec![workspace().join("deploy")];
    while let Some(dir) = dirs.pop() {
        for entry in fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
                continue;
            }
            let bytes = fs::read(&path).unwrap();
            let first = text(bytes.split(|&b| b == b'\n').next().unwrap_or_default());
            if first.starts_with("#!") && (first.ends_with("bash") || first.ends_with("/sh") || first.ends_with(" sh"))
            {
                found.push(path);
            }
        }
    }
    found.sort();
    found
}

#[test]
fn every_shell_script_under_deploy_parses_and_is_executable() {
    let scripts = shell_scripts();
    for expected in [SETUP, WORKERS] {
        assert!(scripts.contains(&deploy(expected)), "{expected} is not among the shell scripts found: {scripts:?}");
    }
    for script in &scripts {
        let out = output(Command::new("bash").arg("-n").arg(script), "bash");
        assert!(out.status.success(), "bash -n {}: {}", script.display(), describe(&out));
        let mode = fs::metadata(script).unwrap().permissions().mode();
        assert!(mode & 0o111 != 0, "{} is not executable (mode {mode:o})", script.display());
    }
}

// ---- the Slurm worker script ----

/// The worker script with the environment of a Slurm array task and nothing else.
fn slurm_task(home: &Path, tmp: &Path) -> Command {
    let mut command = Command::new(deploy(WORKERS));
    command
        .env_clear()
        .env("PATH", std::env::var_os("PATH").unwrap_or_else(|| "/usr/bin:/bin".into()))
        .env("HOME", home)
        .env("TMPDIR", tmp)
        .env("SLURM_JOB_ID", "4242")
        .env("SLURM_ARRAY_JOB_ID", "4240")
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_CPUS_PER_TASK", "6")
        .env("SLURMD_NODENAME", "node17")
        .env("RMUQ_SERVER_BIN", env!("CARGO_BIN_EXE_rmuq-server"));
    command
}

#[test]
fn the_slurm_dry_run_prints_the_worker_command_without_the_password() {
    let dir = tempfile::tempdir().unwrap();
    let url = format!("postgres://rmuq:{ENCODED}@db.example:5433/rmuq?sslmode=require");
    let out = output(slurm_task(dir.path(), dir.path()).env("RMUQ_DRY_RUN", "1").env("RMUQ_DB", &url), "bash");
    assert!(out.status.success(), "{}", describe(&out));
    let stdout = text(&out.stdout);
    let line = stdout
        .lines()
        .find(|l| l.contains(env!("CARGO_BIN_EXE_rmuq-server")))
        .unwrap_or_else(|| panic!("no rmuq-server command printed: {}", describe(&out)));
    let words: Vec<&str> = line.split(' ').collect();
    let after = |flag: &str| {
        let at = words.iter().position(|w| *w == flag).unwrap_or_else(|| panic!("no {flag} in: {line}"));
        *words.get(at + 1).unwrap_or_else(|| panic!("{flag} has no value in: {line}"))
    };
    // The password is moved from the URL into the server's environment.
    assert!(after("--db").starts_with("postgres://rmuq@db.example:5433/rmuq"), "{line}");
    assert!(line.starts_with("PGPASSWORD=*** "), "the password should reach the server as PGPASSWORD: {line}");
    assert_eq!(after("--threads"), "6", "{line}");
    let socket = Path::new(after("--socket"));
    assert!(socket.starts_with(dir.path()) && socket.ends_with("rmuq.sock"), "the socket belongs in TMPDIR: {line}");
    assert_server_flags("the Slurm script", words.iter().copied());
    assert_no_password("the dry run's output", &stdout);
    assert_no_password("the dry run's log", &text(&out.stderr));
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0, "a dry run made files");
}

#[test]
fn the_slurm_script_refuses_without_a_url_and_with_a_url_file_others_can_read() {
    let dir = tempfile::tempdir().unwrap();
    let run = |env: &[(&str, &str)]| {
        let mut command = slurm_task(dir.path(), dir.path());
        command.env("RMUQ_DRY_RUN", "1");
        for (name, value) in env {
            command.env(name, value);
        }
        output(&mut command, "bash")
    };

    // HOME has no ~/.config/rmuq/db-url and RMUQ_DB is unset.
    let out = run(&[]);
    assert!(!out.status.success(), "started without a database URL: {}", describe(&out));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("no database URL") && stderr.contains("RMUQ_DB"), "{}", describe(&out));
    assert!(!text(&out.stdout).contains("--db"), "printed a command anyway: {}", describe(&out));

    let file = dir.path().join("db-url");
    fs::write(&file, "postgres://rmuq:secret@db.example/rmuq\n").unwrap();
    fs::set_permissions(&file, fs::Permissions::from_mode(0o644)).unwrap();
    let out = run(&[("RMUQ_DB_FILE", file.to_str().unwrap())]);
    assert!(!out.status.success(), "used a URL file others can read: {}", describe(&out));
    assert!(text(&out.stderr).contains("readable by others"), "{}", describe(&out));

    fs::set_permissions(&file, fs::Permissions::from_mode(0o600)).unwrap();
    let out = run(&[("RMUQ_DB_FILE", file.to_str().unwrap())]);
    assert!(out.status.success(), "{}", describe(&out));
    assert!(text(&out.stdout).contains("--db postgres://rmuq@db.example/rmuq"), "{}", describe(&out));

    // A SQLite file cannot be shared by workers on several nodes.
    let out = run(&[("RMUQ_DB", "/var/lib/rmuq/rmuq.db")]);
    assert!(!out.status.success(), "took a SQLite path: {}", describe(&out));
    assert!(text(&out.stderr).contains("postgres://"), "{}", describe(&out));
}

// ---- the PostgreSQL setup script ----

#[test]
fn the_setup_dry_run_prints_initdb_and_pg_ctl_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (data, socket) = (dir.path().join("data"), dir.path().join("run"));
    let setup = |password: Option<&str>| {
        let mut command = Command::new(deploy(SETUP));
        command.args(["--dry-run", "--port", "55999", "--data-dir"]).arg(&data).arg("--socket-dir").arg(&socket);
        match password {
            Some(p) => command.env("RMUQ_DB_PASSWORD", p),
            None => command.env_remove("RMUQ_DB_PASSWORD"),
        };
        output(&mut command, "bash")
    };

    let out = setup(Some(PASSWORD));
    assert!(out.status.success(), "{}", describe(&out));
    let stdout = text(&out.stdout);
    let bin = binaries();
    let find = |program: &str, tail: &str| {
        let program = bin.join(program).display().to_string();
        stdout
            .lines()
            .find(|l| l.contains(&format!("{program} ")) && l.ends_with(tail))
            .unwrap_or_else(|| panic!("no `{program} … {tail}` in the dry run:\n{stdout}"))
    };
    let initdb = find("initdb", "");
    assert!(initdb.contains(&format!("-D {}", data.display())), "{initdb}");
    assert!(initdb.contains("--auth-host=scram-sha-256") && initdb.contains("--auth-local=peer"), "{initdb}");
    let start = find("pg_ctl", " start");
    assert!(start.contains(&format!("-D {}", data.display())), "{start}");
    if is_root() {
        for line in [initdb, start] {
            assert!(line.starts_with("runuser -u postgres -- "), "as root PostgreSQL must run as postgres: {line}");
        }
    }
    assert!(stdout.contains("CREATE ROLE rmuq LOGIN PASSWORD '***'"), "{stdout}");
    assert!(stdout.contains("postgres://rmuq:***@localhost:55999/rmuq"), "{stdout}");
    assert_no_password("the dry run's output", &stdout);
    assert_no_password("the dry run's log", &text(&out.stderr));
    assert!(!data.exists() && !socket.exists(), "the dry run made directories");

    let out = setup(None);
    assert!(!out.status.success(), "ran without a password: {}", describe(&out));
    assert!(text(&out.stderr).contains("no password"), "{}", describe(&out));
}

/// `program` as the cluster's user: postgres when this process is root.
fn as_cluster_user(program: &Path) -> Command {
    if is_root() {
        let mut command = Command::new("runuser");
        command.args(["-u", "postgres", "--"]).arg(program);
        command
    } else {
        Command::new(program)
    }
}

/// A cluster made by the setup script in a temporary directory, on a free
/// TCP port of 127.0.0.1; stopped when dropped.
struct ScriptCluster {
    bin: PathBuf,
    data: PathBuf,
    port: u16,
    /// Removed after the stop (fields drop after `drop`).
    dir: tempfile::TempDir,
}

impl ScriptCluster {
    /// Runs the setup script for real; returns the cluster and the script's output.
    fn make() -> (ScriptCluster, Output) {
        let bin = binaries();
        let dir = tempfile::Builder::new().prefix("rmuq-deploy").tempdir().unwrap();
        if is_root() {
            // The script runs PostgreSQL as postgres, which must reach the directory.
            let chown = Command::new("chown").arg("postgres:postgres").arg(dir.path()).status().unwrap();
            assert!(chown.success(), "chown of the cluster's directory to postgres failed");
        }
        let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        // Made before the script runs, so that a failure after its start still stops it.
        let cluster = ScriptCluster { bin, data: dir.path().join("data"), port, dir };
        let out = output(
            Command::new(deploy(SETUP))
                .args(["--listen", "127.0.0.1", "--port", &port.to_string(), "--data-dir"])
                .arg(&cluster.data)
                .arg("--socket-dir")
                .arg(cluster.dir.path().join("run"))
                .env("RMUQ_DB_PASSWORD", PASSWORD),
            "bash",
        );
        assert!(out.status.success(), "setup-postgres.sh failed: {}", describe(&out));
        (cluster, out)
    }

    /// `sql` through psql over TCP, as the role rmuq with `password`.
    fn psql(&self, password: &str, sql: &str) -> Output {
        let port = self.port.to_string();
        output(
            Command::new(self.bin.join("psql"))
                .args(["-X", "-At", "-h", "127.0.0.1", "-p", &port, "-U", "rmuq", "-d", "rmuq", "-c", sql])
                .env("PGPASSWORD", password)
                .env("PGPASSFILE", "/dev/null")
                .env("PGCONNECT_TIMEOUT", "10"),
            "psql",
        )
    }
}

impl Drop for ScriptCluster {
    fn drop(&mut self) {
        let stop = ["-m", "immediate", "-w", "stop"];
        let _ = as_cluster_user(&self.bin.join("pg_ctl")).arg("-D").arg(&self.data).args(stop).output();
    }
}

#[test]
fn the_setup_script_makes_a_cluster_its_role_reaches_with_its_password_only() {
    let (cluster, out) = ScriptCluster::make();
    let stdout = text(&out.stdout);
    let url = format!("--db postgres://rmuq:***@127.0.0.1:{}/rmuq", cluster.port);
    assert!(stdout.contains(&url), "the script should print {url}: {}", describe(&out));
    assert_no_password("the script's output", &stdout);
    assert_no_password("the script's log", &text(&out.stderr));

    let ok = cluster.psql(PASSWORD, "SELECT current_user, current_database()");
    assert!(ok.status.success(), "psql as rmuq with its password: {}", describe(&ok));
    assert_eq!(text(&ok.stdout).trim(), "rmuq|rmuq");
    let wrong = cluster.psql("not the password", "SELECT 1");
    assert!(!wrong.status.success(), "a wrong password got in: {}", describe(&wrong));
    assert!(text(&wrong.stderr).contains("password authentication failed"), "{}", describe(&wrong));

    // TCP always asks for the password; nothing is trusted.
    let hba = fs::read_to_string(cluster.data.join("pg_hba.conf")).unwrap();
    for line in hba.lines().filter(|l| l.starts_with("host")) {
        assert!(line.ends_with("scram-sha-256"), "pg_hba.conf: {line}");
    }
    assert!(!hba.contains("trust"), "pg_hba.conf trusts someone:\n{hba}");
    let log = fs::read_to_string(cluster.data.join("startup.log")).unwrap();
    assert_no_password("PostgreSQL's log", &log);
}

/// The worker script running, in a process group of its own; the group is
/// killed when dropped, so a failed test leaves no server behind.
struct Worker {
    child: Child,
}

impl Worker {
    fn wait_for(&mut self, limit: Duration) -> Option<ExitStatus> {
        let until = Instant::now() + limit;
        while Instant::now() < until {
            if let Some(status) = self.child.try_wait().unwrap() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        None
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // SAFETY: kill has no memory preconditions; a negative pid names the process group.
        unsafe { libc::kill(-(self.child.id() as libc::pid_t), libc::SIGKILL) };
        let _ = self.child.wait();
    }
}

/// The processes whose parent is `parent`.
fn children(parent: u32) -> Vec<u32> {
    let parent = parent.to_string();
    let mut found = Vec::new();
    for entry in fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(status) = fs::read_to_string(entry.path().join("status")) else { continue };
        if status.lines().find_map(|l| l.strip_prefix("PPid:")).map(str::trim) == Some(parent.as_str()) {
            found.push(pid);
        }
    }
    found
}

#[test]
fn a_slurm_worker_runs_rmuq_server_on_the_setup_scripts_cluster_and_stops_on_sigterm() {
    let (cluster, _) = ScriptCluster::make();
    let home = tempfile::tempdir().unwrap();
    let tmp = home.path().join("tmp");
    fs::create_dir(&tmp).unwrap();
    let log_path = home.path().join("worker.log");
    let log = || fs::read_to_string(&log_path).unwrap_or_default();
    let url = format!("postgres://rmuq:{ENCODED}@127.0.0.1:{}/rmuq", cluster.port);

    let mut command = slurm_task(home.path(), &tmp);
    command.env("RMUQ_DB", &url).env("SLURM_CPUS_PER_TASK", "1").env("RUST_LOG", "info");
    command.stdout(Stdio::piped()).stderr(fs::File::create(&log_path).unwrap()).process_group(0);
    let mut worker = Worker { child: command.spawn().expect("the worker script starts") };
    let stdout = worker.child.stdout.take().unwrap();
    let (send, lines) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if send.send(line).is_err() {
                break;
            }
        }
    });
    let first = lines
        .recv_timeout(Duration::from_secs(120))
        .unwrap_or_else(|e| panic!("the worker did not say where it listens ({e}); its log:\n{}", log()));
    let socket = first
        .strip_prefix("rmuq-server listening on unix://")
        .unwrap_or_else(|| panic!("unexpected first line {first:?}; the log:\n{}", log()));
    let socket = PathBuf::from(socket);
    assert!(socket.starts_with(&tmp) && socket.exists(), "the socket {} should be in TMPDIR", socket.display());

    // Every user of a node can read a command line, only its own user the
    // environment: the URL is on the first without its password.
    let servers = children(worker.child.id());
    assert_eq!(servers.len(), 1, "the script should run one rmuq-server, its children are {servers:?}");
    let cmdline = text(&fs::read(format!("/proc/{}/cmdline", servers[0])).unwrap()).replace('\0', " ");
    assert!(cmdline.contains(&format!("--db postgres://rmuq@127.0.0.1:{}/rmuq", cluster.port)), "{cmdline}");
    assert!(cmdline.contains("--threads 1"), "{cmdline}");
    assert_no_password("the server's command line", &cmdline);

    // The server made its tables: it got in with the password.
    let tables = cluster.psql(PASSWORD, "SELECT count(*) FROM pg_tables WHERE schemaname = 'public'");
    assert!(tables.status.success(), "{}", describe(&tables));
    let count: u32 = text(&tables.stdout).trim().parse().unwrap();
    assert!(count > 0, "rmuq-server made no tables in the cluster; its log:\n{}", log());

    // Slurm signals the batch shell (--signal=B:TERM@…); the script passes
    // SIGTERM on and the server stops cleanly.
    // SAFETY: kill has no memory preconditions.
    assert_eq!(unsafe { libc::kill(worker.child.id() as libc::pid_t, libc::SIGTERM) }, 0);
    let status = worker
        .wait_for(Duration::from_secs(60))
        .unwrap_or_else(|| panic!("the worker did not stop within 60 s of SIGTERM; its log:\n{}", log()));
    assert!(status.success(), "the worker exited with {status}; its log:\n{}", log());
    assert!(log().contains("rmuq-server exited with status 0"), "{}", log());
    assert!(!socket.exists(), "the socket is left behind");
    assert_eq!(fs::read_dir(&tmp).unwrap().count(), 0, "the worker left its directory in TMPDIR");
    assert_no_password("the worker's log", &log());
}

// ---- Kubernetes ----

/// Every document of every Kubernetes file as PyYAML reads it, by file name.
fn kubernetes_documents() -> serde_json::Map<String, Value> {
    const PARSE: &str = "import json, sys, yaml\n\
        print(json.dumps({p: list(yaml.safe_load_all(open(p))) for p in sys.argv[1:]}))";
    let python = python::python();
    let out = python.command().current_dir(workspace().join("deploy")).args(["-c", PARSE]).args(KUBERNETES).output();
    let out = out.expect("python3 runs");
    assert!(out.status.success(), "PyYAML cannot read the Kubernetes files: {}", describe(&out));
    match serde_json::from_slice::<Value>(&out.stdout).unwrap() {
        Value::Object(files) => files,
        other => panic!("expected an object, got {other}"),
    }
}

fn strings(value: &Value) -> Vec<&str> {
    value
        .as_array()
        .unwrap_or_else(|| panic!("expected a list, got {value}"))
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect()
}

#[test]
fn the_kubernetes_files_parse_and_agree_with_each_other_and_with_the_server() {
    let files = kubernetes_documents();
    let one = |file: &str, kind: &str| -> Value {
        let documents = files[file].as_array().unwrap();
        let found: Vec<&Value> = documents.iter().filter(|d| d["kind"] == kind).collect();
        assert_eq!(found.len(), 1, "{file} should hold one {kind}");
        found[0].clone()
    };
    let secret = one("kubernetes/secret.example.yaml", "Secret");
    let deployment = one("kubernetes/deployment.yaml", "Deployment");
    let service = one("kubernetes/service.yaml", "Service");
    let kustomization = one("kubernetes/kustomization.yaml", "Kustomization");

    let pod = &deployment["spec"]["template"]["spec"];
    let containers = pod["containers"].as_array().unwrap();
    let server = containers.iter().find(|c| c["name"] == "rmuq-server").expect("a container named rmuq-server");
    let args = strings(&server["args"]);
    let value_of = |flag: &str| {
        args.iter()
            .copied()
            .find_map(|a| a.strip_prefix(flag).and_then(|rest| rest.strip_prefix('=')))
            .unwrap_or_else(|| panic!("no {flag}=… in the Deployment's args {args:?}"))
    };
    assert_server_flags("the Deployment", args.iter().copied());

    // --db comes from the Secret through an environment variable.
    let env = server["env"].as_array().unwrap();
    for arg in &args {
        if let Some((_, rest)) = arg.split_once("$(") {
            let name = rest.split_once(')').map(|(n, _)| n).unwrap_or_else(|| panic!("unclosed $( in {arg}"));
            assert!(env.iter().any(|e| e["name"] == name), "{arg} names {name}, which the container does not define");
        }
    }
    let db = value_of("--db");
    let var =
        db.strip_prefix("$(").and_then(|v| v.strip_suffix(')')).unwrap_or_else(|| panic!("--db={db}: not $(VAR)"));
    let from = &env.iter().find(|e| e["name"] == var).unwrap()["valueFrom"]["secretKeyRef"];
    assert_eq!(from["name"], secret["metadata"]["name"], "the Deployment reads another Secret than the example's");
    let key = from["key"].as_str().expect("a secretKeyRef key");
    let data = secret.get("stringData").or_else(|| secret.get("data")).expect("the Secret has data");
    let example = data.get(key).unwrap_or_else(|| panic!("secret.example.yaml has no key {key}"));
    assert!(example.as_str().unwrap().starts_with("postgres://"), "the example URL: {example}");

    // Off loopback the listener needs TLS, from a mounted Secret.
    let listen = value_of("--listen");
    let port: u16 = listen.rsplit(':').next().unwrap().parse().unwrap();
    assert!(!listen.starts_with("127."), "the replicas should listen beyond loopback: {listen}");
    let mounts = server["volumeMounts"].as_array().unwrap();
    let volumes = pod["volumes"].as_array().unwrap();
    for flag in ["--tls-cert", "--tls-key"] {
        let file = value_of(flag);
        let mount = mounts
            .iter()
            .find(|m| file.starts_with(m["mountPath"].as_str().unwrap()))
            .unwrap_or_else(|| panic!("{flag}={file} is not in a mounted volume"));
        let volume = volumes.iter().find(|v| v["name"] == mount["name"]).unwrap();
        assert!(volume["secret"]["secretName"].is_string(), "{flag} should come from a Secret: {volume}");
    }

    // Readiness through grpc.health.v1 on the TLS listener.
    let probe = strings(&server["readinessProbe"]["exec"]["command"]);
    assert!(probe[0].ends_with("grpc_health_probe"), "{probe:?}");
    assert!(probe.contains(&format!("-addr=127.0.0.1:{port}").as_str()) && probe.contains(&"-tls"), "{probe:?}");

    // The kubelet's SIGKILL must not cut the server's own graceful stop
    // (up to a grace for the studies, one for the connections).
    let grace: f64 = value_of("--shutdown-grace").parse().unwrap();
    let period = pod["terminationGracePeriodSeconds"].as_f64().expect("terminationGracePeriodSeconds");
    assert!(period > 2.0 * grace, "terminationGracePeriodSeconds {period} within twice --shutdown-grace {grace}");
    for bound in ["requests", "limits"] {
        for resource in ["cpu", "memory"] {
            assert!(server["resources"][bound][resource].is_string(), "no resources.{bound}.{resource}");
        }
    }

    // The Service reaches the container's port on the pods' labels.
    assert_eq!(service["spec"]["type"], "ClusterIP");
    let service_port = &service["spec"]["ports"][0];
    assert_eq!(service_port["port"], 50051);
    let container_port = server["ports"].as_array().unwrap().iter().find(|p| p["containerPort"] == port).unwrap();
    assert!(service_port["targetPort"] == container_port["name"] || service_port["targetPort"] == port);
    let labels = pod_labels(&deployment);
    for (name, value) in service["spec"]["selector"].as_object().unwrap() {
        assert_eq!(labels.get(name), Some(value), "the Service selects label {name} the pods lack");
    }

    // kustomize applies the Deployment and the Service, never the example Secret.
    let resources = strings(&kustomization["resources"]);
    assert!(resources.contains(&"deployment.yaml") && resources.contains(&"service.yaml"), "{resources:?}");
    assert!(!resources.contains(&"secret.example.yaml"), "kubectl apply -k would apply the placeholder Secret");
    for resource in &resources {
        assert!(deploy("kubernetes").join(resource).is_file(), "kustomization.yaml names a missing {resource}");
    }
    let image = server["image"].as_str().unwrap();
    let image_name = image.rsplit_once(':').map_or(image, |(name, _)| name);
    for entry in kustomization["images"].as_array().into_iter().flatten() {
        assert_eq!(entry["name"], image_name, "kustomization.yaml retags another image than the Deployment's");
    }
}

fn pod_labels(deployment: &Value) -> serde_json::Map<String, Value> {
    deployment["spec"]["template"]["metadata"]["labels"].as_object().expect("pod labels").clone()
}

// ---- the systemd unit ----

/// The values of `key` in `[section]` of a systemd unit.
fn unit_values(unit: &str, section: &str, key: &str) -> Vec<String> {
    let mut current = "";
    let mut values = Vec::new();
    for line in unit.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('#') || line.starts_with(';') {
            continue;
        }
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            current = name;
            continue;
        }
        let (k, v) = line.split_once('=').unwrap_or_else(|| panic!("not a key=value line: {line}"));
        if current == section && k.trim() == key {
            values.push(v.trim().to_owned());
        }
    }
    values
}

#[test]
fn the_postgres_unit_passes_systemd_analyze_verify_and_matches_the_setup_script() {
    let unit = fs::read_to_string(deploy(UNIT)).unwrap();
    let one = |key: &str| {
        let values = unit_values(&unit, "Service", key);
        assert_eq!(values.len(), 1, "[Service] {key}= should be set once: {values:?}");
        values[0].clone()
    };
    assert_eq!(one("Type"), "notify");
    assert_eq!(one("User"), "postgres");
    assert_eq!(one("ExecStart"), "/usr/lib/postgresql/15/bin/postgres -D /var/lib/rmuq/postgres");
    assert_eq!(one("ReadWritePaths"), "/var/lib/rmuq/postgres");
    assert_eq!(one("RuntimeDirectory"), "rmuq-postgres");
    assert_eq!(unit_values(&unit, "Install", "WantedBy"), ["multi-user.target"]);
    // The unit runs the cluster the script makes by default, whose socket
    // directory is the unit's RuntimeDirectory.
    let script = fs::read_to_string(deploy(SETUP)).unwrap();
    for default in ["\ndata_dir=/var/lib/rmuq/postgres\n", "\nsocket_dir=/run/rmuq-postgres\n"] {
        assert!(script.contains(default), "setup-postgres.sh lacks the default {}", default.trim());
    }

    // Verified as installed here: with the PostgreSQL version this machine has.
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("rmuq-postgres.service");
    fs::write(&copy, unit.replace("/usr/lib/postgresql/15/bin", binaries().to_str().unwrap())).unwrap();
    let out = output(Command::new("systemd-analyze").arg("verify").arg(&copy), "systemd-analyze (Debian's systemd)");
    assert!(out.status.success(), "systemd-analyze verify: {}", describe(&out));
    // An unknown key or a bad value is only a warning: none is allowed.
    let stderr = text(&out.stderr);
    let warnings: Vec<&str> = stderr.lines().filter(|l| l.contains("rmuq-postgres")).collect();
    assert!(warnings.is_empty(), "systemd-analyze verify warns about the unit:\n{}", warnings.join("\n"));
}

// ---- the guide ----

#[test]
fn docs_deploy_names_every_deployment_file() {
    let guide = fs::read_to_string(workspace().join("docs/deploy.md")).unwrap();
    for file in [SETUP, UNIT, WORKERS].into_iter().chain(KUBERNETES) {
        assert!(guide.contains(&format!("deploy/{file}")), "docs/deploy.md does not mention deploy/{file}");
    }
}
