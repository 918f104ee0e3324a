//! A server started inside the `rmuq` process, for `rmuq run` with no server around.
//!
//! A newcomer's first command should not need a second terminal. When no
//! server answers, `rmuq run` starts the real server crate in-process, on
//! loopback and an ephemeral port, with its SQLite database in the
//! platform's data directory (the standalone server's default database), so the study is queued, stored and streamed
//! exactly as on a shared server, and stays listed there afterwards.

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
}

impl Embedded {
    /// Starts a server on 127.0.0.1 with an ephemeral port and `threads`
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
        let config = Config {
            listen: (std::net::Ipv4Addr::LOCALHOST, 0).into(),
            db: database.clone(),
            threads,
            ..Config::default()
        };
        let server = rmuq_server::start(config)
            .await
            .map_err(|e| Error::Failure(format!("cannot start the embedded server: {e}")))?;
        let address = format!("http://{}", server.local_addr());
        Ok(Embedded { server, address, database })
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
