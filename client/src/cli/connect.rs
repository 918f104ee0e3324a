//! Finding a server: the one named, the local socket, or an embedded one;
//! and the caller's credentials for a TCP server (a token from `RMUQ_TOKEN`
//! or a file) and how long a request waits out its rate limit.

use std::path::PathBuf;
use std::time::Duration;

use super::Global;
use crate::client::{self, Client, Options};
use crate::embedded::Embedded;
use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::rate_limit::Notice;

/// Client options from the global flags: the token from `--token-file`
/// (`RMUQ_TOKEN_FILE`) or else `RMUQ_TOKEN`.
pub fn options(global: &Global) -> Result<Options> {
    let token = match &global.token_file {
        Some(path) => Some(client::read_token_file(path)?),
        None => std::env::var("RMUQ_TOKEN").ok().map(|t| t.trim().to_string()).filter(|t| !t.is_empty()),
    };
    Ok(Options {
        owner: global.owner.clone().unwrap_or_default(),
        token,
        tls_ca: global.tls_ca.clone(),
        rate_limit_wait: Duration::from_secs_f64(global.rate_limit_wait),
        // A wait is said even with --quiet: without it a rate-limited run
        // looks stuck. It goes to stderr, never among the results.
        on_wait: Notice::new(|wait| eprintln!("rmuq: {wait}")),
        ..Options::default()
    })
}

/// Connects to `--server`, or to the local socket.
pub async fn connect(global: &Global) -> Result<Client> {
    let address = global.server.clone().unwrap_or_else(client::default_server);
    Client::connect(&address, options(global)?).await.map_err(|e| match (e, &global.server) {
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

/// Connects to `--server`; without one, to the local socket, and when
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
    let probe = Options { connect_timeout: Duration::from_millis(500), ..options(global)? };
    let local = client::default_server();
    match Client::connect(&local, probe).await {
        Ok(client) => Ok(Connection { client, embedded: None }),
        Err(Error::Unreachable(_)) => {
            let embedded = Embedded::start(data_dir, threads).await?;
            progress.note(&format!(
                "no server answers at {local}: started an embedded server at {} (database {})",
                embedded.address(),
                embedded.database().display()
            ));
            let client = Client::connect(embedded.address(), options(global)?).await?;
            Ok(Connection { client, embedded: Some(embedded) })
        }
        Err(e) => Err(e),
    }
}
