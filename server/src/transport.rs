//! The listeners and the limits of the connections on them.
//!
//! The Unix socket is the default listener because the kernel tells the
//! server who is at the other end (see [`crate::identity`]) and the file's
//! mode says who may connect at all: local users need no token. A TCP
//! listener is added only when asked for; it needs a token per request,
//! and off loopback it also needs TLS, because a bearer token in plaintext
//! on a network is a password given to everyone on the path.
//!
//! tonic leaves a connection's resources unbounded by default; the
//! [`Transport`] settings bound each of them (streams per connection,
//! requests in flight, header size, a unary deadline, keepalive pings that
//! close dead peers, a handshake timeout for TLS, an idle timeout that
//! closes a connection whose peer never speaks) so that a client that
//! connects and stays silent costs one small task, and only for a while.

use std::net::SocketAddr;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Deserialize;
use tokio::net::UnixListener;
use tokio_stream::wrappers::UnixListenerStream;

/// Connection limits (`[transport]` in the config file).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Transport {
    /// HTTP/2 streams (calls) open at once on one connection.
    pub max_streams_per_connection: u32,
    /// Requests being handled at once, every connection together (a watch
    /// counts until its stream opens).
    pub max_concurrent_requests: usize,
    /// Largest request header block, bytes (a huge header is refused by HTTP/2).
    pub max_header_bytes: u32,
    /// Seconds a unary call may take on the server before it is cut with DEADLINE_EXCEEDED.
    pub request_timeout_seconds: f64,
    /// Seconds between HTTP/2 keepalive pings on an idle connection.
    pub keepalive_interval_seconds: f64,
    /// Seconds a ping may go unanswered before the connection is closed.
    pub keepalive_timeout_seconds: f64,
    /// Seconds a TLS client has to finish its handshake.
    pub tls_handshake_timeout_seconds: f64,
    /// Seconds a connection may go without a byte from its peer before it
    /// is closed (see [`crate::idle`]); more than a keepalive ping's
    /// interval plus its timeout, so that only a silent peer is cut.
    pub idle_timeout_seconds: f64,
    /// Requests per second one owner may send, on average (0: no limit).
    pub requests_per_second_per_owner: f64,
    /// Requests one owner may send at once above that rate.
    pub request_burst_per_owner: f64,
}

impl Default for Transport {
    fn default() -> Transport {
        Transport {
            max_streams_per_connection: 64,
            max_concurrent_requests: 1_024,
            max_header_bytes: 16 << 10,
            request_timeout_seconds: 60.0,
            keepalive_interval_seconds: 30.0,
            keepalive_timeout_seconds: 20.0,
            tls_handshake_timeout_seconds: 10.0,
            idle_timeout_seconds: 120.0,
            requests_per_second_per_owner: 50.0,
            request_burst_per_owner: 200.0,
        }
    }
}

impl Transport {
    /// The first setting out of range, named, with its range.
    pub fn check(&self) -> Result<(), String> {
        let seconds = [
            ("request_timeout_seconds", self.request_timeout_seconds),
            ("keepalive_interval_seconds", self.keepalive_interval_seconds),
            ("keepalive_timeout_seconds", self.keepalive_timeout_seconds),
            ("tls_handshake_timeout_seconds", self.tls_handshake_timeout_seconds),
            ("idle_timeout_seconds", self.idle_timeout_seconds),
        ];
        for (name, value) in seconds {
            if !(value > 0.0 && value <= 86_400.0) {
                return Err(format!("transport.{name} must be in (0, 86400] seconds (got {value})"));
            }
        }
        for (name, value) in [
            ("requests_per_second_per_owner", self.requests_per_second_per_owner),
            ("request_burst_per_owner", self.request_burst_per_owner),
        ] {
            if !(0.0..=1e9).contains(&value) {
                return Err(format!("transport.{name} must be in [0, 1e9] (got {value})"));
            }
        }
        if self.requests_per_second_per_owner > 0.0 && self.request_burst_per_owner < 1.0 {
            return Err("transport.request_burst_per_owner must be at least 1 when a rate is set".into());
        }
        let ping = self.keepalive_interval_seconds + self.keepalive_timeout_seconds;
        if self.idle_timeout_seconds <= ping {
            return Err(format!(
                "transport.idle_timeout_seconds must exceed keepalive_interval_seconds + keepalive_timeout_seconds \
                 ({ping}), or healthy idle connections would be cut (got {})",
                self.idle_timeout_seconds
            ));
        }
        if self.max_streams_per_connection == 0 || self.max_concurrent_requests == 0 {
            return Err("transport.max_streams_per_connection and max_concurrent_requests must be at least 1".into());
        }
        if !(1024..=1 << 20).contains(&self.max_header_bytes) {
            return Err(format!(
                "transport.max_header_bytes must be in [1024, 1048576] (got {})",
                self.max_header_bytes
            ));
        }
        Ok(())
    }

    pub fn request_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.request_timeout_seconds)
    }

    pub fn keepalive_interval(&self) -> Duration {
        Duration::from_secs_f64(self.keepalive_interval_seconds)
    }

    pub fn keepalive_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.keepalive_timeout_seconds)
    }

    pub fn tls_handshake_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.tls_handshake_timeout_seconds)
    }

    pub fn idle_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.idle_timeout_seconds)
    }
}

/// TLS files of the TCP listener (PEM).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsFiles {
    /// The server's certificate chain.
    pub cert: PathBuf,
    /// Its private key.
    pub key: PathBuf,
    /// When set, clients must present a certificate signed by this CA.
    pub client_ca: Option<PathBuf>,
}

/// `$XDG_RUNTIME_DIR/rmuq/rmuq.sock`, else `/tmp/rmuq-UID/rmuq.sock`: the
/// socket of a user's own server. The system service sets `/run/rmuq/rmuq.sock`.
pub fn default_socket() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from).filter(|p| p.is_absolute()) {
        Some(dir) => dir.join("rmuq").join("rmuq.sock"),
        None => std::env::temp_dir().join(format!("rmuq-{}", crate::os_user::current_uid())).join("rmuq.sock"),
    }
}

/// The system service's socket (`deploy/rmuq-server.toml`).
pub const SYSTEM_SOCKET: &str = "/run/rmuq/rmuq.sock";

/// Binds the Unix socket at `path` with `mode`.
///
/// A socket file left by a server that died is replaced, but a socket that
/// still answers is another server's, and is refused rather than stolen. The
/// directory is created (mode 0755 when new: the socket's own mode decides
/// who connects).
pub fn bind_socket(path: &Path, mode: u32) -> std::io::Result<UnixListenerStream> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    if path.exists() {
        if std::os::unix::net::UnixStream::connect(path).is_ok() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::AddrInUse,
                "another server is listening on this socket",
            ));
        }
        std::fs::remove_file(path)?;
    }
    let listener = UnixListener::bind(path)?;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode))?;
    Ok(UnixListenerStream::new(listener))
}

/// Whether a TCP listener on `addr` is reachable from other machines.
pub fn off_loopback(addr: &SocketAddr) -> bool {
    !addr.ip().is_loopback()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_in_range_and_bad_settings_are_named() {
        assert_eq!(Transport::default().check(), Ok(()));
        let bad = Transport { request_timeout_seconds: f64::INFINITY, ..Transport::default() };
        assert!(bad.check().unwrap_err().contains("request_timeout_seconds"));
        let cuts_pings = Transport { idle_timeout_seconds: 40.0, ..Transport::default() };
        assert!(cuts_pings.check().unwrap_err().contains("idle_timeout_seconds must exceed"));
        let bad = Transport { requests_per_second_per_owner: -1.0, ..Transport::default() };
        assert!(bad.check().unwrap_err().contains("requests_per_second_per_owner"));
        let bad = Transport { max_header_bytes: 10, ..Transport::default() };
        assert!(bad.check().unwrap_err().contains("max_header_bytes"));
    }

    #[test]
    fn a_stale_socket_is_replaced_and_a_live_one_refused() {
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        let _guard = rt.enter();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a/rmuq.sock");
        let live = bind_socket(&path, 0o600).unwrap();
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(bind_socket(&path, 0o600).unwrap_err().kind(), std::io::ErrorKind::AddrInUse);
        drop(live);
        bind_socket(&path, 0o660).expect("a socket nobody answers on is stale");
    }

    #[test]
    fn loopback_is_told_from_the_network() {
        assert!(!off_loopback(&"127.0.0.1:1".parse().unwrap()));
        assert!(!off_loopback(&"[::1]:1".parse().unwrap()));
        assert!(off_loopback(&"0.0.0.0:1".parse().unwrap()));
        assert!(off_loopback(&"192.0.2.1:1".parse().unwrap()));
    }
}
