//! Server settings: defaults, an optional TOML file, and command-line flags
//! over both (in that order of precedence, lowest first).
//!
//! The file exists for the shared-workstation case, where a systemd unit
//! should not carry a long command line; every key mirrors a flag of the
//! same name (see `deploy/rmuq-server.toml` and `docs/server.md`).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Deserialize;

use crate::identity::Access;
use crate::limits::Limits;
use crate::transport::{TlsFiles, Transport};

/// Everything [`crate::start`] needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    // Listeners and identity.
    /// The Unix socket local users connect to (`None`: no socket).
    pub socket: Option<PathBuf>,
    /// Permission bits of the socket file: who may connect (0o660: the
    /// server's user and group).
    pub socket_mode: u32,
    /// A TCP listener beside the socket (`None`: none); port 0 picks a free
    /// port (see `ServerHandle::tcp_addr`). Every TCP request needs a token.
    pub listen: Option<SocketAddr>,
    /// TLS of the TCP listener; required off loopback.
    pub tls: Option<TlsFiles>,
    /// Serve plaintext TCP off loopback anyway (tokens travel in the clear).
    pub insecure_plaintext_on_network: bool,
    /// Admins and visibility.
    pub access: Access,
    /// Connection limits.
    pub transport: Transport,
    /// Where `/metrics` is served, Prometheus text over HTTP (`None`: not served).
    pub metrics: Option<SocketAddr>,
    /// Where the dashboard is served (`None`: not served); HTTPS with the
    /// TCP listener's certificate when `tls` is set, required off loopback.
    pub http: Option<SocketAddr>,
    /// Names besides the loopback ones and the bound address that the
    /// dashboard answers to (the `Host` header); the first is the one its
    /// login links use.
    pub http_hosts: Vec<String>,
    // Store, engine and queue.
    /// The SQLite database file, created with its schema if missing.
    pub db: PathBuf,
    /// Engine worker threads (0: one per core).
    pub threads: usize,
    /// Studies running at once; they share the worker threads.
    pub max_running: usize,
    pub limits: Limits,
    /// How long a shutdown waits for running studies to finish their window.
    pub shutdown_grace: Duration,
    /// How long a study whose run fails on the store is retried before it
    /// fails with the store's error (see [`crate::retry`]); default 10 minutes.
    pub store_retry_for: Duration,
    // Several servers on one PostgreSQL (ignored on SQLite).
    /// This server's name, kept with the studies it holds (`None`: `host:pid`).
    pub server_name: Option<String>,
    /// How long a claim on a study lasts unless renewed (see
    /// [`crate::lease`]); default 15 s, at least 0.3 s.
    pub lease: Duration,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            socket: Some(crate::transport::default_socket()),
            socket_mode: 0o660,
            listen: None,
            tls: None,
            insecure_plaintext_on_network: false,
            access: Access::default(),
            transport: Transport::default(),
            metrics: None,
            http: None,
            http_hosts: Vec::new(),
            db: default_db(),
            threads: 0,
            max_running: 1,
            limits: Limits::default(),
            shutdown_grace: Duration::from_secs(10),
            store_retry_for: crate::retry::DEFAULT_RETRY_FOR,
            server_name: None,
            lease: crate::lease::DEFAULT_LEASE,
        }
    }
}

/// `$XDG_DATA_HOME/rmuq/server.db`, else `~/.local/share/rmuq/server.db`,
/// else `rmuq-server.db` in the working directory.
pub fn default_db() -> PathBuf {
    let data = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute())
        .or_else(|| std::env::var_os("HOME").map(|home| Path::new(&home).join(".local/share")));
    match data {
        Some(dir) => dir.join("rmuq").join("server.db"),
        None => PathBuf::from("rmuq-server.db"),
    }
}

/// How log lines are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum LogFormat {
    /// Human-readable lines.
    #[default]
    Text,
    /// One JSON object per line, for log collectors.
    Json,
}

/// The TOML configuration file: every key optional, unknown keys refused.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    // Listeners and identity.
    pub socket: Option<PathBuf>,
    /// Octal in TOML: `socket_mode = 0o660`.
    pub socket_mode: Option<u32>,
    pub listen: Option<SocketAddr>,
    pub tls: Option<TlsFiles>,
    pub insecure_plaintext_on_network: Option<bool>,
    pub access: Option<Access>,
    pub transport: Option<Transport>,
    pub metrics: Option<SocketAddr>,
    pub http: Option<SocketAddr>,
    pub http_hosts: Option<Vec<String>>,
    // Store, engine and queue.
    pub db: Option<PathBuf>,
    pub threads: Option<usize>,
    pub max_running: Option<usize>,
    pub log_format: Option<LogFormat>,
    /// Seconds.
    pub shutdown_grace: Option<f64>,
    /// Seconds.
    pub store_retry_for: Option<f64>,
    pub server_name: Option<String>,
    /// Seconds.
    pub lease_seconds: Option<f64>,
    #[serde(default)]
    pub limits: Option<Limits>,
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: {source}")]
    Parse { path: PathBuf, source: toml::de::Error },
    #[error("{path}: {message}")]
    Seconds { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

/// The longest period a setting in seconds takes: a year. Past it
/// `Duration::from_secs_f64` would overflow, and no wait needs more.
pub const MAX_SECONDS: f64 = 365.0 * 24.0 * 3600.0;

/// A period in seconds given as `name`, checked before it becomes a `Duration`.
pub fn seconds(name: &str, value: f64) -> Result<Duration, String> {
    if !(0.0..=MAX_SECONDS).contains(&value) {
        return Err(format!("{name} must be a number of seconds in 0 ..= {MAX_SECONDS} (got {value})"));
    }
    Ok(Duration::from_secs_f64(value))
}

impl ConfigFile {
    pub fn read(path: &Path) -> Result<ConfigFile, ConfigError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| ConfigError::Read { path: path.to_owned(), source })?;
        let file: ConfigFile =
            toml::from_str(&text).map_err(|source| ConfigError::Parse { path: path.to_owned(), source })?;
        let periods = [
            ("shutdown_grace", file.shutdown_grace),
            ("store_retry_for", file.store_retry_for),
            ("lease_seconds", file.lease_seconds),
        ];
        for (name, value) in periods {
            if let Some(value) = value {
                seconds(name, value).map_err(|message| ConfigError::Seconds { path: path.to_owned(), message })?;
            }
        }
        let invalid = |message: String| ConfigError::Invalid { path: path.to_owned(), message };
        if let Some(transport) = &file.transport {
            transport.check().map_err(invalid)?;
        }
        if file.socket_mode.is_some_and(|m| m > 0o777) {
            return Err(invalid(format!(
                "socket_mode must be in 0o000..=0o777 (got {:#o})",
                file.socket_mode.unwrap_or(0)
            )));
        }
        Ok(file)
    }

    /// `config` with this file's settings applied (as checked by [`ConfigFile::read`]).
    pub fn apply(&self, mut config: Config) -> Config {
        config.socket = self.socket.clone().or(config.socket);
        config.socket_mode = self.socket_mode.unwrap_or(config.socket_mode);
        config.listen = self.listen.or(config.listen);
        config.tls = self.tls.clone().or(config.tls);
        config.insecure_plaintext_on_network =
            self.insecure_plaintext_on_network.unwrap_or(config.insecure_plaintext_on_network);
        config.access = self.access.clone().unwrap_or(config.access);
        config.transport = self.transport.unwrap_or(config.transport);
        config.metrics = self.metrics.or(config.metrics);
        config.http = self.http.or(config.http);
        config.http_hosts = self.http_hosts.clone().unwrap_or(config.http_hosts);
        config.db = self.db.clone().unwrap_or(config.db);
        config.threads = self.threads.unwrap_or(config.threads);
        config.max_running = self.max_running.unwrap_or(config.max_running);
        let period = |value: Option<f64>, default| value.and_then(|v| seconds("", v).ok()).unwrap_or(default);
        config.shutdown_grace = period(self.shutdown_grace, config.shutdown_grace);
        config.store_retry_for = period(self.store_retry_for, config.store_retry_for);
        config.lease = period(self.lease_seconds, config.lease);
        config.server_name = self.server_name.clone().or(config.server_name);
        config.limits = self.limits.unwrap_or(config.limits);
        config
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_file_parses_and_applies() {
        let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/rmuq-server.toml"));
        let file = ConfigFile::read(path).unwrap();
        let config = file.apply(Config::default());
        assert_eq!(config.socket, Some(PathBuf::from(crate::transport::SYSTEM_SOCKET)));
        assert_eq!(config.socket_mode, 0o660);
        assert!(config.listen.is_none_or(|addr| addr.ip().is_loopback()));
        assert_eq!(config.access.admin_group.as_deref(), Some("rmuq-admin"));
        assert_eq!(config.transport, Transport::default());
        assert_eq!(config.db, PathBuf::from("/var/lib/rmuq/rmuq.db"));
        assert_eq!(file.log_format, Some(LogFormat::Json));
        assert!(config.limits.max_samples > 0);
    }

    #[test]
    fn partial_limits_keep_the_other_defaults_and_typos_are_refused() {
        let file: ConfigFile = toml::from_str("[limits]\nmax_watchers = 3").unwrap();
        let limits = file.apply(Config::default()).limits;
        assert_eq!(limits, Limits { max_watchers: 3, ..Limits::default() });
        assert!(toml::from_str::<ConfigFile>("max_runing = 2").is_err());
        assert!(toml::from_str::<ConfigFile>("[limits]\nmax_sample = 2").is_err());
    }

    #[test]
    fn periods_beyond_a_year_or_negative_are_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        for (text, name) in [("shutdown_grace = 1e20", "shutdown_grace"), ("store_retry_for = -1.0", "store_retry_for")]
        {
            let path = dir.path().join("c.toml");
            std::fs::write(&path, text).unwrap();
            let refused = ConfigFile::read(&path).unwrap_err().to_string();
            assert!(refused.contains(name) && refused.contains("0 ..="), "{refused}");
        }
        assert!(seconds("x", f64::INFINITY).is_err() && seconds("x", f64::NAN).is_err());
        assert_eq!(seconds("x", MAX_SECONDS).unwrap().as_secs(), MAX_SECONDS as u64);
        let file: ConfigFile = toml::from_str("store_retry_for = 2.5").unwrap();
        assert_eq!(file.apply(Config::default()).store_retry_for, Duration::from_millis(2500));
    }

    #[test]
    fn defaults_listen_on_the_socket_only() {
        let config = Config::default();
        assert!(config.socket.as_ref().is_some_and(|p| p.ends_with("rmuq.sock")));
        assert_eq!((config.listen, config.socket_mode), (None, 0o660));
        assert_eq!((config.threads, config.max_running), (0, 1));
    }

    #[test]
    fn out_of_range_transport_settings_name_their_key() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, "[transport]\nrequest_timeout_seconds = -1").unwrap();
        let message = ConfigFile::read(&path).unwrap_err().to_string();
        assert!(message.contains("transport.request_timeout_seconds"), "{message}");
        std::fs::write(&path, "socket_mode = 0o1777").unwrap();
        assert!(ConfigFile::read(&path).unwrap_err().to_string().contains("socket_mode"));
    }
}
