//! `rmuq ui`: signs a browser into the server's dashboard.
//!
//! The command is already authenticated the way every command is (the
//! socket's peer credentials, or a token), so it asks the server for a
//! one-time link in that caller's name and hands it to the browser; the
//! browser never sees a token. The link works once, within a minute.

use std::process::{Command, Stdio};

use super::Global;
use super::connect::connect;
use crate::error::Result;

pub async fn ui(global: &Global, no_open: bool) -> Result<()> {
    let link = connect(global).await?.login_link().await?;
    println!("{}", link.url);
    if !global.quiet {
        eprintln!("a one-time link that signs a browser in as {} (valid for a minute, once)", link.owner);
    }
    if !no_open && !open(&link.url) && !global.quiet {
        eprintln!("no browser could be started (xdg-open): open the link yourself");
    }
    Ok(())
}

/// Opens `url` with the desktop's browser; false if none could be started.
fn open(url: &str) -> bool {
    Command::new("xdg-open").arg(url).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::null()).spawn().is_ok()
}
