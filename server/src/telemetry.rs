//! Log set-up for the `rmuq-server` binary.
//!
//! The library never installs a subscriber (a program embedding the server,
//! like the `rmuq` CLI, owns its logging); the binary calls [`init`] once.
//! `RUST_LOG` filters as usual (default `info`); every line about a study
//! carries its id through the `study` span. Colours only on a terminal: a
//! log file or a journal would keep the escape codes as noise.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

use crate::config::LogFormat;

pub fn init(format: LogFormat) {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal());
    match format {
        LogFormat::Text => builder.init(),
        LogFormat::Json => builder.json().with_current_span(true).with_span_list(true).init(),
    }
}
