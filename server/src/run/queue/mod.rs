//! The queue task: the one owner of which studies wait, which run, and who
//! listens; its loop and the commands it takes are here, each kind of work
//! it does in a file of its own.
//!
//! Handlers never touch this state; they send a [`Command`] and await the
//! reply (the tokio-console pattern). Serializing every change through one
//! task makes the rules simple to state and to keep: a request id is looked
//! up and inserted without a race, the per-owner queue limit is exact, a
//! study is cancelled either before its runner starts or through its cancel
//! flag, never both, and shutdown sees a consistent set of running studies.
//! The task stores before it answers, so an acknowledged study survives a
//! crash.
//!
//! A store that fails (see [`crate::retry`]) never wedges the queue: a run
//! that fails on it is held and retried, nothing new starts while it fails,
//! and every refusal it causes is UNAVAILABLE with reason STORE_FAILED, so
//! clients retry.
//!
//! On a store that several servers share ([`crate::store::claims`]) the
//! waiting studies are the database's, not this task's: it claims the next
//! one whenever it has a free slot (at once after a create or a finished
//! run here, and every [`CLAIM_POLL`] for studies created elsewhere), the
//! per-owner limits are counted in the database, and a cancel of a study
//! that another server runs is recorded there for its holder to act on.
//!
//! The files of the queue's work:
//! - [`admission`]: whether a created study (or an evaluation's batch) may
//!   queue, under the owner's limits;
//! - [`cancel`]: a cancel, before a study starts, while it runs here, or
//!   while it runs on another server;
//! - [`ends`]: a run that stopped, and a study ended without running;
//! - [`recovery`]: living through a failing store: held studies, probes,
//!   and giving up after the retry period.

mod admission;
mod cancel;
mod ends;
mod recovery;

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::State;
use tokio::sync::{mpsc, oneshot};
use tokio::time::Instant;
use tonic::{Code, Status};
use tracing::{info, warn};

use super::part;
use super::runner::{self, Ended, Run};
use crate::health::Health;
use crate::lease::CLAIM_POLL;
use crate::live;
use crate::record::{self, now};
use crate::retry::{Backoff, Failing};
use crate::run::Shared;
use crate::scheduler::{Entry, Scheduler};
use crate::status::{not_found, shutting_down};
use crate::store::claims::{ClaimRequest, Claimed};
use crate::store::{Fence, NewStudy, StoreError, StudyId, StudyRow};

type Reply<T> = oneshot::Sender<Result<T, Status>>;

pub enum Command {
    Create {
        new: NewStudy,
        reply: Reply<StudyRow>,
    },
    /// The studies of an evaluation's designs, admitted together or not at all.
    CreateBatch {
        batch: Vec<NewStudy>,
        reply: Reply<Vec<StudyRow>>,
    },
    Cancel {
        id: StudyId,
        reply: Reply<StudyRow>,
    },
    Delete {
        id: StudyId,
        reply: Reply<()>,
    },
    /// The live events of an unfinished study (`None` once it is finished).
    Subscribe {
        id: StudyId,
        reply: oneshot::Sender<Option<live::Subscription>>,
    },
    /// From a runner: its study has stopped.
    Finished {
        id: StudyId,
        ended: Ended,
    },
    /// Stop starting studies, stop the running ones at their next window,
    /// and answer once they are stored.
    Shutdown {
        reply: oneshot::Sender<()>,
    },
}

/// The handlers' side of the queue task.
#[derive(Clone, Debug)]
pub struct QueueHandle {
    tx: mpsc::Sender<Command>,
    /// On a shared store, the parts of split studies this server runs.
    parts: Option<Arc<part::Worker>>,
}

impl QueueHandle {
    async fn call<T>(&self, make: impl FnOnce(oneshot::Sender<T>) -> Command) -> Result<T, Status> {
        let (reply, answer) = oneshot::channel();
        self.tx.send(make(reply)).await.map_err(|_| shutting_down())?;
        answer.await.map_err(|_| shutting_down())
    }

    pub async fn create(&self, new: NewStudy) -> Result<StudyRow, Status> {
        self.call(|reply| Command::Create { new, reply }).await?
    }

    /// Queues every study of a batch, in order; the owner's queue limits
    /// are checked for the whole batch first.
    pub async fn create_batch(&self, batch: Vec<NewStudy>) -> Result<Vec<StudyRow>, Status> {
        self.call(|reply| Command::CreateBatch { batch, reply }).await?
    }

    pub async fn cancel(&self, id: StudyId) -> Result<StudyRow, Status> {
        self.call(|reply| Command::Cancel { id, reply }).await?
    }

    pub async fn delete(&self, id: StudyId) -> Result<(), Status> {
        self.call(|reply| Command::Delete { id, reply }).await?
    }

    pub async fn subscribe(&self, id: StudyId) -> Result<Option<live::Subscription>, Status> {
        self.call(|reply| Command::Subscribe { id, reply }).await
    }

    /// Returns once every running study has stopped and is stored, and
    /// every part this server ran is given back.
    pub async fn shutdown(&self) {
        let _ = self.call(|reply| Command::Shutdown { reply }).await;
        if let Some(parts) = &self.parts {
            parts.stopped().await;
        }
    }
}

struct Running {
    entry: Entry,
    cancel: Arc<AtomicBool>,
    /// Cancel requests waiting for the runner to stop.
    waiters: Vec<Reply<StudyRow>>,
}

struct Queue {
    shared: Arc<Shared>,
    /// Weak, so that the task ends when the last handle is dropped.
    tx: mpsc::WeakSender<Command>,
    max_running: usize,
    scheduler: Scheduler,
    running: HashMap<StudyId, Running>,
    /// One broadcast per unfinished study.
    live: HashMap<StudyId, live::Sender>,
    stopping: bool,
    stopped: Vec<oneshot::Sender<()>>,
    health: Health,
    /// How long a study is retried on a failing store before it fails.
    retry_for: Duration,
    /// False from a store failure until a probe write succeeds; nothing starts meanwhile.
    store_ok: bool,
    backoff: Backoff,
    probe_at: Option<Instant>,
    /// On a shared store: when to claim next (`None`: no free slot, or the store fails).
    claim_at: Option<Instant>,
    /// Studies whose run failed on the store, waiting for it in queue order.
    held: Vec<Entry>,
    /// On a shared store: studies whose run failed on it, to give back to
    /// the queue once it heals (else their leases run out first).
    released: Vec<(StudyId, Fence)>,
    /// Every study that failed on the store and has not ended since.
    failing: HashMap<StudyId, Failing>,
}

/// What the queue task is started with.
pub struct Settings {
    /// Studies running at once (at least 1).
    pub max_running: usize,
    /// How long a study is retried on a failing store; see [`crate::retry`].
    pub store_retry_for: Duration,
    pub health: Health,
}

/// Rebuilds the queue from the store and starts its task. Studies that were
/// running when the server last stopped go back in the queue: they rerun from
/// step 0 (their stored windows are verified, not sent again).
///
/// On a shared store a server whose name was given takes back at once the
/// studies it held under that name (it is the same server, restarted);
/// one with a made-up name leaves them until their leases run out, and
/// they are then claimed like any other.
pub async fn start(shared: Arc<Shared>, settings: Settings) -> Result<QueueHandle, StoreError> {
    let mut scheduler = Scheduler::default();
    let mut live = HashMap::new();
    let unfinished = match &shared.cluster {
        Some(cluster) => {
            info!(server = %cluster.server, lease_seconds = cluster.lease.as_secs_f64(), "sharing the queue of the database");
            if let (true, Some(claims)) = (cluster.named, shared.store.claims()) {
                for id in claims.release_held_by(&cluster.server).await? {
                    info!(study = id, "requeued: this server was running it when it last stopped");
                }
            }
            Vec::new()
        }
        None => shared.store.unfinished().await?,
    };
    for row in unfinished {
        if row.state == State::Running {
            shared.store.requeue(row.id, Fence::Attempt(row.attempts)).await?;
            info!(study = row.id, steps_done = row.steps_done, "requeued: it was running when the server stopped");
        }
        let sample_steps = record::sample_steps(&row);
        scheduler.push(Entry { id: row.id, owner: row.owner, priority: row.priority, sample_steps });
        live.insert(row.id, live::channel());
    }
    let (tx, rx) = mpsc::channel(256);
    let parts = part::Worker::start(shared.clone(), settings.max_running);
    // On a shared store, look for work at once: other servers may have queued some.
    let claim_at = shared.cluster.is_some().then(Instant::now);
    let queue = Queue {
        shared,
        tx: tx.downgrade(),
        max_running: settings.max_running.max(1),
        scheduler,
        running: HashMap::new(),
        live,
        stopping: false,
        stopped: Vec::new(),
        health: settings.health,
        retry_for: settings.store_retry_for,
        store_ok: true,
        backoff: Backoff::default(),
        probe_at: None,
        claim_at,
        held: Vec::new(),
        released: Vec::new(),
        failing: HashMap::new(),
    };
    tokio::spawn(queue.run(rx));
    Ok(QueueHandle { tx, parts })
}

impl Queue {
    async fn run(mut self, mut rx: mpsc::Receiver<Command>) {
        self.schedule();
        loop {
            let (probe_at, claim_at) = (self.probe_at, self.claim_at);
            tokio::select! {
                command = rx.recv() => match command {
                    Some(command) => self.handle(command).await,
                    None => return,
                },
                () = tokio::time::sleep_until(probe_at.unwrap_or_else(Instant::now)), if probe_at.is_some() => {
                    self.probe().await;
                }
                () = tokio::time::sleep_until(claim_at.unwrap_or_else(Instant::now)), if claim_at.is_some() => {
                    self.claim().await;
                }
            }
            self.schedule();
        }
    }

    fn is_shared(&self) -> bool {
        self.shared.cluster.is_some()
    }

    /// Whether another study may start now: a slot is free, the store takes
    /// writes and no shutdown has begun.
    fn may_start_another(&self) -> bool {
        !self.stopping && self.store_ok && self.running.len() < self.max_running
    }

    async fn handle(&mut self, command: Command) {
        match command {
            Command::Create { new, reply } => {
                let _ = reply.send(self.create(new).await);
            }
            Command::CreateBatch { batch, reply } => {
                let _ = reply.send(self.create_batch(batch).await);
            }
            Command::Cancel { id, reply } => self.cancel(id, reply).await,
            Command::Delete { id, reply } => {
                let _ = reply.send(self.delete(id).await);
            }
            Command::Subscribe { id, reply } => {
                let _ = reply.send(self.live.get(&id).map(|tx| tx.subscribe()));
            }
            Command::Finished { id, ended } => self.finished(id, ended).await,
            Command::Shutdown { reply } => self.shutdown(reply),
        }
    }

    /// Starts queued studies while there are free slots and the store takes
    /// writes; on a shared store, asks for a claim at once instead.
    fn schedule(&mut self) {
        if self.is_shared() {
            return;
        }
        while self.may_start_another() {
            let per_owner = self.shared.limits.max_running_per_owner;
            let running = &self.running;
            let may_start =
                |owner: &str| per_owner == 0 || running.values().filter(|r| r.entry.owner == owner).count() < per_owner;
            let Some(entry) = self.scheduler.pop(may_start) else { return };
            if !self.launch(entry, None) {
                return;
            }
        }
    }

    /// Spawns the runner of `entry` (with its claimed row on a shared
    /// store); false once the queue is going away.
    fn launch(&mut self, entry: Entry, claimed: Option<StudyRow>) -> bool {
        let Some(done) = self.tx.upgrade() else { return false };
        let cancel = Arc::new(AtomicBool::new(false));
        let events = self.live.entry(entry.id).or_insert_with(live::channel).clone();
        // A rerun makes its check points again from the first.
        events.forget_checks();
        info!(study = entry.id, owner = %entry.owner, priority = entry.priority, "starting");
        let lost = Arc::new(AtomicBool::new(false));
        let (id, shared) = (entry.id, self.shared.clone());
        let run = Run { id, shared, claimed, cancel: cancel.clone(), lost, events };
        runner::spawn(run, move |ended| async move {
            let _ = done.send(Command::Finished { id, ended }).await;
        });
        self.running.insert(entry.id, Running { entry, cancel, waiters: Vec::new() });
        true
    }

    /// On a shared store: claims studies while this server has free slots,
    /// then looks again after [`CLAIM_POLL`] if a slot is still free.
    async fn claim(&mut self) {
        self.claim_at = None;
        let shared = self.shared.clone();
        let (Some(claims), Some(cluster)) = (shared.store.claims(), &shared.cluster) else { return };
        while self.may_start_another() {
            let request = ClaimRequest {
                server: cluster.server.clone(),
                lease: cluster.lease,
                max_running_per_owner: shared.limits.max_running_per_owner,
                time: now(),
            };
            match shared.metrics.timed("claim", claims.claim(&request)).await {
                Ok(Some(Claimed { row, taken_over })) => {
                    if taken_over {
                        shared.metrics.took_over();
                        info!(study = row.id, attempt = row.attempts, "taking over: its holder's lease ran out");
                    }
                    let sample_steps = record::sample_steps(&row);
                    let entry = Entry { id: row.id, owner: row.owner.clone(), priority: row.priority, sample_steps };
                    if !self.launch(entry, Some(row)) {
                        return;
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    warn!(error = %e, "could not claim a study");
                    return self.store_failing().await;
                }
            }
        }
        if self.may_start_another() {
            self.claim_at = Some(Instant::now() + CLAIM_POLL);
        }
    }

    /// Claims at once (a study was created, or a slot freed).
    fn claim_soon(&mut self) {
        if self.is_shared() && self.store_ok && !self.stopping {
            self.claim_at = Some(Instant::now());
        }
    }

    async fn delete(&mut self, id: StudyId) -> Result<(), Status> {
        let store = self.shared.store.clone();
        let row = self.stored(store.get(id).await).await?.ok_or_else(|| not_found(id))?;
        if !row.is_final() || self.running.contains_key(&id) {
            return Err(error::status(
                Code::FailedPrecondition,
                reason::STUDY_NOT_FINISHED,
                format!("{} is {}; cancel it first", record::name(id), row.state.as_str_name()),
            ));
        }
        self.stored(store.delete(id).await).await?;
        info!(study = id, "deleted");
        Ok(())
    }

    fn shutdown(&mut self, reply: oneshot::Sender<()>) {
        if !self.stopping {
            info!(running = self.running.len(), "stopping: running studies finish their window and are requeued");
        }
        self.stopping = true;
        self.shared.stopping.store(true, Ordering::Relaxed);
        for run in self.running.values() {
            run.cancel.store(true, Ordering::Relaxed);
        }
        if self.running.is_empty() {
            let _ = reply.send(());
        } else {
            self.stopped.push(reply);
        }
        if !self.scheduler.is_empty() {
            info!(queued = true, "queued studies stay queued until the next start");
        }
    }
}
