//! A server started inside the `rmuq` process, for `rmuq run` with no server around.
//!
//! A newcomer's first command should not need a second terminal. When no
//! server answers, `rmuq run` starts the real server crate in-process, on a
//! private Unix socket (in a fresh directory of mode 0700, so no other user
//! can connect, and no TCP port is opened), with its SQLite database in the
//! platform's data directory (the standalone server's default database), so
//! the study is queued, stored and streamed exactly as on a shared server,
//! and stays listed there afterwards.

use std::path::{Path, PathBuf};

use rmuq_server::{Config, ServerHandle};

use crate::error::{Error, Result};

/// The database file inside a data directory given with `--data-dir`.
pub const DATABASE: &str = "server.db";

/// A running in-process server.
pub struct Embedded {
    server: ServerHandle,
    address: String,
    database: PathBuf,
    /// The socket's private directory, removed when the server stops.
    _socket_dir: tempfile::TempDir,
}

impl Embedded {
    /// Starts a server on a private socket with `threads`
    /// engine workers (0: one per core). Its database is `server.db` in
    /// `data_dir`, or the standalone server's default database
    /// (`~/.local/share/rmuq/server.db` on Linux), so the study stays listed.
    pub async fn start(data_dir: Option<PathBuf>, threads: usize) -> Result<Embedded> {
        let database = match data_dir {
            Some(dir) => dir.join(DATABASE),
            None => rmuq_server::config::default_db(),
        };
        if let Some(dir) = database.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create the data directory", e))?;
        }
        // tempfile makes the directory with mode 0700: only this user reaches the socket.
        let socket_dir = tempfile::Builder::new()
            .prefix("rmuq-embedded-")
            .tempdir()
            .map_err(|e| Error::Failure(format!("cannot make a private directory for the embedded server: {e}")))?;
        let socket = socket_dir.path().join("rmuq.sock");
        let config = Config {
            socket: Some(socket.clone()),
            socket_mode: 0o600,
            listen: None,
            db: database.clone(),
            threads,
            ..Config::default()
        };
        let server = rmuq_server::start(config)
            .await
            .map_err(|e| Error::Failure(format!("cannot start the embedded server: {e}")))?;
        let address = format!("unix://{}", socket.display());
        Ok(Embedded { server, address, database, _socket_dir: socket_dir })
    }

    pub fn address(&self) -> &str {
        &self.address
    }

    pub fn database(&self) -> &Path {
        &self.database
    }

    /// Stops the server (studies still running are left for the next start).
    pub async fn stop(self) {
        self.server.shutdown().await;
    }
}
