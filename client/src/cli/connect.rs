//! Finding a server: the one named, the default address, or an embedded one.

use std::path::PathBuf;
use std::time::Duration;

use super::Global;
use crate::client::{Client, DEFAULT_SERVER, Options};
use crate::embedded::Embedded;
use crate::error::{Error, Result};
use crate::progress::Progress;

/// Client options from the global flags.
pub fn options(global: &Global) -> Options {
    Options { owner: global.owner.clone(), ..Options::default() }
}

/// Connects to `--server`, or to the default address.
pub async fn connect(global: &Global) -> Result<Client> {
    let address = global.server.as_deref().unwrap_or(DEFAULT_SERVER);
    Client::connect(address, options(global)).await.map_err(|e| match (e, &global.server) {
        (Error::Unreachable(m), None) => Error::Unreachable(format!(
            "{m}; start one with `rmuq-server`, pass --server ADDRESS, or use `rmuq run` to start one in-process"
        )),
        (e, _) => e,
    })
}

/// A client, and the embedded server behind it when one had to be started.
pub struct Connection {
    pub client: Client,
    pub embedded: Option<Embedded>,
}

/// Connects to `--server`; without one, to the default address, and when
/// nothing answers there, to a server started in this process.
pub async fn connect_or_embed(
    global: &Global,
    data_dir: Option<PathBuf>,
    threads: usize,
    progress: &Progress,
) -> Result<Connection> {
    if global.server.is_some() {
        return Ok(Connection { client: connect(global).await?, embedded: None });
    }
    let probe = Options { connect_timeout: Duration::from_millis(500), ..options(global) };
    match Client::connect(DEFAULT_SERVER, probe).await {
        Ok(client) => Ok(Connection { client, embedded: None }),
        Err(Error::Unreachable(_)) => {
            let embedded = Embedded::start(data_dir, threads).await?;
            progress.note(&format!(
                "no server answers at {DEFAULT_SERVER}: started an embedded server at {} (database {})",
                embedded.address(),
                embedded.database().display()
            ));
            let client = Client::connect(embedded.address(), options(global)).await?;
            Ok(Connection { client, embedded: Some(embedded) })
        }
        Err(e) => Err(e),
    }
}
