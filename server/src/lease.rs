//! Holding a study claimed from a shared store: the lease and its renewal.
//!
//! A server of several holds each study it runs for a lease of
//! [`Cluster::lease`] (see [`crate::store::claims`]); a keeper task renews
//! it every third of that, so two renewals may fail before anyone else may
//! take the study. The keeper is also how a run hears of the rest of the
//! cluster: a cancel asked on another server comes back with a renewal, and
//! a renewal the store fences means another server has the study now. A
//! store that cannot be reached is no proof either way, so the run goes on
//! until its lease has run out without a renewal, and stops then: past that
//! point another server may be rerunning it, and its writes would be
//! refused anyway.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use tokio::task::JoinHandle;
use tokio::time::Instant;
use tracing::{Instrument, info, warn};

use crate::metrics::Metrics;
use crate::store::{Store, StoreError, StudyId};

/// How long a claim lasts unless renewed, by default.
pub const DEFAULT_LEASE: Duration = Duration::from_secs(15);
/// The shortest lease a server takes: renewals every third of it must fit
/// a round trip to the database with room to spare.
pub const MIN_LEASE: Duration = Duration::from_millis(300);

/// On a shared store: how often a server with a free slot looks for work
/// (studies, and parts of split studies) created on other servers.
pub const CLAIM_POLL: Duration = Duration::from_millis(500);

/// What a server sharing its store with others needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Cluster {
    /// Kept with each study this server holds, for operators (`holder`).
    pub server: String,
    pub lease: Duration,
    /// The name was given (`--server-name`), not made up: the same server
    /// after a restart, which may take back what it held at once.
    pub named: bool,
}

impl Cluster {
    pub fn new(server: Option<String>, lease: Duration) -> Cluster {
        let named = server.is_some();
        Cluster { server: server.unwrap_or_else(default_server_name), lease, named }
    }
}

/// `host:pid`: unique among the servers alive at one time.
pub fn default_server_name() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_owned())
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "localhost".into());
    format!("{host}:{}", std::process::id())
}

/// What the keeper tells its run, through flags the run reads between windows.
#[derive(Clone, Debug, Default)]
pub struct Signals {
    /// Stop the engine (a cancel request, or the lease is gone).
    pub cancel: Arc<AtomicBool>,
    /// The lease is gone: the run must not write anything more.
    pub lost: Arc<AtomicBool>,
}

/// The renewal task of one run; dropping it stops the renewals.
pub struct Keeper(JoinHandle<()>);

impl Drop for Keeper {
    fn drop(&mut self) {
        self.0.abort();
    }
}

/// Renews the lease of the run of `attempt` of study `id`, the first time at once.
/// The renewals go to `store` and are counted in `metrics`.
pub fn keep(
    store: Arc<dyn Store>,
    metrics: Arc<Metrics>,
    id: StudyId,
    attempt: u32,
    lease: Duration,
    signals: Signals,
) -> Keeper {
    let span = tracing::Span::current();
    Keeper(tokio::spawn(async move { renew(store, metrics, id, attempt, lease, signals).await }.instrument(span)))
}

async fn renew(
    store: Arc<dyn Store>,
    metrics: Arc<Metrics>,
    id: StudyId,
    attempt: u32,
    lease: Duration,
    signals: Signals,
) {
    let Some(claims) = store.claims() else { return };
    let mut renewed = Instant::now();
    let mut cancel_heard = false;
    loop {
        match metrics.timed("renew", claims.renew(id, attempt, lease)).await {
            Ok(renewal) => {
                metrics.renewed();
                renewed = Instant::now();
                if renewal.cancel_requested && !cancel_heard {
                    info!("a cancel was asked for (on any server): stopping at the end of the window");
                    cancel_heard = true;
                    signals.cancel.store(true, Ordering::Relaxed);
                }
            }
            Err(StoreError::Fenced(_)) => return give_up(&signals, "another run holds the study now"),
            Err(e) if renewed.elapsed() >= lease => {
                return give_up(&signals, &format!("the lease ran out without a renewal ({e})"));
            }
            Err(e) => warn!(error = %e, "could not renew the lease; trying again"),
        }
        tokio::time::sleep(lease / 3).await;
    }
}

fn give_up(signals: &Signals, why: &str) {
    warn!(why, "the claim on the study is lost: stopping without writing more");
    signals.lost.store(true, Ordering::SeqCst);
    signals.cancel.store(true, Ordering::Relaxed);
}
