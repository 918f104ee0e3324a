//! Finding a server: the one named, or the default address.

use super::Global;
use crate::client::{Client, DEFAULT_SERVER, Options};
use crate::error::{Error, Result};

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
