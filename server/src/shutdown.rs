//! Graceful stop, in the order that loses nothing.
//!
//! 1. Health turns NOT_SERVING and the listener stops accepting; open watch
//!    streams end with UNAVAILABLE so their clients can resume elsewhere or
//!    later (they know their last step).
//! 2. Running studies stop at the end of the window they are computing; that
//!    window is stored, and the study is put back in the queue so the next
//!    start reruns it (deterministically, so no client sees a changed step).
//! 3. The database is closed.
//!
//! Each wait is bounded by the grace period, so the process exits within
//! seconds even if a window is slow or a client never reads.

use std::time::Duration;

use tracing::{info, warn};

/// Resolves on SIGINT (Ctrl-C) or SIGTERM (systemd's stop).
pub async fn signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let mut term = signal(SignalKind::terminate()).expect("SIGTERM can be handled");
        tokio::select! {
            _ = tokio::signal::ctrl_c() => info!("SIGINT: shutting down"),
            _ = term.recv() => info!("SIGTERM: shutting down"),
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
        info!("Ctrl-C: shutting down");
    }
}

/// Awaits `step`, giving up after `grace`.
pub async fn within<F: std::future::Future>(grace: Duration, what: &str, step: F) -> Option<F::Output> {
    match tokio::time::timeout(grace, step).await {
        Ok(out) => Some(out),
        Err(_) => {
            warn!(seconds = grace.as_secs_f64(), "{what} did not finish within the grace period");
            None
        }
    }
}
