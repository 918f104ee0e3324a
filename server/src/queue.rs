//! The queue task: the one owner of which studies wait, which run, and who
//! listens.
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

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use prost::Message;
use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use tokio::sync::{mpsc, oneshot};
use tokio::time::Instant;
use tonic::{Code, Status};
use tracing::{info, warn};

use crate::Shared;
use crate::health::Health;
use crate::live::{self, Event};
use crate::record::{self, now};
use crate::retry::{Backoff, Failing};
use crate::runner::{self, Run};
use crate::scheduler::{Entry, Scheduler};
use crate::shards;
use crate::status::{not_found, shutting_down, store_failed, store_unavailable};
use crate::store::claims::{ClaimRequest, Claimed};
use crate::store::{Fence, Nanos, NewStudy, Outcome, StoreError, StudyId, StudyRow};

type Reply<T> = oneshot::Sender<Result<T, Status>>;

/// On a shared store: how often a server with a free slot looks for work
/// created on other servers.
pub const CLAIM_POLL: Duration = Duration::from_millis(500);
/// How often a cancel of a study held by another server reads it again,
/// until its holder has stored it cancelled.
const CANCEL_POLL: Duration = Duration::from_millis(100);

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
        reply: oneshot::Sender<Option<live::Receiver>>,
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

/// How a run stopped, as its runner reports it.
#[derive(Debug)]
pub enum Ended {
    /// In a final state, stored.
    Final,
    /// Stopped for a shutdown and stored as QUEUED, to rerun at the next start.
    Requeued,
    /// The store failed: the study is held and retried (see [`crate::retry`]);
    /// the fence is the run's, for the writes that put it back.
    StoreFailed(StoreError, Fence),
    /// The run lost its claim (another server holds the study now); it wrote nothing more.
    Lost,
}

/// The handlers' side of the queue task.
#[derive(Clone, Debug)]
pub struct QueueHandle {
    tx: mpsc::Sender<Command>,
    /// On a shared store, the parts of split studies this server runs.
    parts: Option<Arc<shards::Worker>>,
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

    pub async fn subscribe(&self, id: StudyId) -> Result<Option<live::Receiver>, Status> {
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
    let parts = shards::Worker::start(shared.clone(), settings.max_running);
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
        info!(study = entry.id, owner = %entry.owner, priority = entry.priority, "starting");
        let lost = Arc::new(AtomicBool::new(false));
        let run =
            Run { id: entry.id, shared: self.shared.clone(), claimed, cancel: cancel.clone(), lost, events, done };
        runner::spawn(run);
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

    /// The number and the samples × steps of `owner`'s waiting studies:
    /// the database's on a shared store, else this queue's (held ones too).
    async fn queued_of(&mut self, owner: &str) -> Result<(usize, u64), Status> {
        let shared = self.shared.clone();
        if let Some(claims) = shared.store.claims() {
            return self.stored(claims.queued_by(owner).await).await;
        }
        let count = self.scheduler.queued_by(owner) + self.held.iter().filter(|e| e.owner == owner).count();
        Ok((count, self.scheduler.queued_sample_steps_by(owner)))
    }

    async fn create(&mut self, new: NewStudy) -> Result<StudyRow, Status> {
        if self.stopping {
            return Err(shutting_down());
        }
        let store = self.shared.store.clone();
        let earlier = match new.request_id.is_empty() {
            true => None,
            false => self.stored(store.by_request_id(&new.owner, &new.request_id).await).await?,
        };
        if let Some(row) = earlier {
            if row.priority == new.priority && row.spec == new.spec {
                return Ok(row);
            }
            return Err(error::status(
                Code::AlreadyExists,
                reason::REQUEST_ID_REUSED,
                format!(
                    "request_id {:?} was already used for {} with a different request",
                    new.request_id,
                    record::name(row.id)
                ),
            ));
        }
        let limit = self.shared.limits.max_queued_per_owner;
        let (count, queued) = self.queued_of(&new.owner).await?;
        if count >= limit {
            return Err(error::status(
                Code::ResourceExhausted,
                reason::QUEUE_FULL,
                format!("owner {:?} already has {limit} queued studies (the limit); wait for some to start", new.owner),
            ));
        }
        let work = self.shared.limits.max_queued_sample_steps_per_owner;
        let sample_steps = new.sample_steps;
        if sample_steps > work {
            // Waiting would not help: say what to change instead.
            return Err(error::status(
                Code::ResourceExhausted,
                reason::OWNER_LIMIT,
                format!(
                    "this study is {sample_steps} sample-steps (samples × reported steps), more than \
                     max_queued_sample_steps_per_owner = {work} lets one owner queue; use fewer samples or steps"
                ),
            ));
        }
        if queued.saturating_add(sample_steps) > work {
            return Err(error::status(
                Code::ResourceExhausted,
                reason::OWNER_LIMIT,
                format!(
                    "owner {:?} has {queued} sample-steps queued and this study adds {sample_steps}, over \
                     max_queued_sample_steps_per_owner = {work}; wait for some to start",
                    new.owner
                ),
            ));
        }
        let row = self.stored(store.insert(new).await).await?;
        info!(study = row.id, owner = %row.owner, priority = row.priority, "queued");
        if self.is_shared() {
            self.claim_soon();
        } else {
            self.live.insert(row.id, live::channel());
            self.scheduler.push(Entry { id: row.id, owner: row.owner.clone(), priority: row.priority, sample_steps });
        }
        Ok(row)
    }

    /// A batch is admitted only if the owner's limits take all of it (those
    /// already created under their request id count as done), so a refusal
    /// queues nothing. A store failure part way leaves the earlier studies
    /// queued; a repeat with the same request id returns them and creates
    /// the rest.
    async fn create_batch(&mut self, batch: Vec<NewStudy>) -> Result<Vec<StudyRow>, Status> {
        let Some(first) = batch.first() else { return Ok(Vec::new()) };
        let owner = first.owner.clone();
        let store = self.shared.store.clone();
        let (mut count, mut work) = (0usize, 0u64);
        for new in &batch {
            let earlier = match new.request_id.is_empty() {
                true => None,
                false => self.stored(store.by_request_id(&new.owner, &new.request_id).await).await?,
            };
            if earlier.is_none() {
                count += 1;
                work = work.saturating_add(new.sample_steps);
            }
        }
        let limit = self.shared.limits.max_queued_per_owner;
        let (queued, queued_work) = self.queued_of(&owner).await?;
        if queued + count > limit {
            return Err(error::status(
                Code::ResourceExhausted,
                reason::QUEUE_FULL,
                format!(
                    "owner {owner:?} has {queued} queued studies and this evaluation adds {count}, over the limit of \
                     {limit} (max_queued_per_owner); wait for some to start"
                ),
            ));
        }
        let most = self.shared.limits.max_queued_sample_steps_per_owner;
        if queued_work.saturating_add(work) > most {
            return Err(error::status(
                Code::ResourceExhausted,
                reason::OWNER_LIMIT,
                format!(
                    "owner {owner:?} has {queued_work} sample-steps queued and this evaluation adds {work}, over \
                     max_queued_sample_steps_per_owner = {most}; wait for some to start"
                ),
            ));
        }
        let mut rows = Vec::with_capacity(batch.len());
        for new in batch {
            rows.push(self.create(new).await?);
        }
        Ok(rows)
    }

    async fn cancel(&mut self, id: StudyId, reply: Reply<StudyRow>) {
        if let Some(run) = self.running.get_mut(&id) {
            // The engine stops at the end of the current window; the runner
            // stores the state and `finished` answers.
            info!(study = id, "cancelling the running study");
            run.cancel.store(true, Ordering::Relaxed);
            run.waiters.push(reply);
            return;
        }
        if self.is_shared() {
            return self.cancel_elsewhere(id, reply).await;
        }
        let _ = reply.send(self.cancel_queued(id).await);
    }

    async fn cancel_queued(&mut self, id: StudyId) -> Result<StudyRow, Status> {
        let store = self.shared.store.clone();
        let row = self.stored(store.get(id).await).await?.ok_or_else(|| not_found(id))?;
        let held = self.failing.get(&id).map(|f| f.fence).filter(|_| self.held.iter().any(|e| e.id == id));
        let fence = match held {
            Some(fence) => fence,
            None if self.scheduler.contains(id) => Fence::Queued,
            None => return Err(finished(&row)),
        };
        if row.is_final() {
            return Err(finished(&row));
        }
        // Out of the queue only once the store says so: a failed cancel leaves it waiting.
        let ended = self.end_cancelled(id, fence).await;
        self.stored(ended).await?;
        self.stored(store.get(id).await).await?.ok_or_else(|| not_found(id))
    }

    /// Stores a study that has not started as cancelled.
    async fn end_cancelled(&mut self, id: StudyId, fence: Fence) -> Result<(), StoreError> {
        self.end_unstarted(id, fence, cancelled_unstarted(), &cancel_status()).await?;
        info!(study = id, "cancelled while queued");
        Ok(())
    }

    /// On a shared store, the cancel of a study this server does not run:
    /// a queued one ends here; a running one is asked, through the database,
    /// of whichever server holds it (or will claim it, if its holder died),
    /// and the answer waits until that server has stored it cancelled.
    async fn cancel_elsewhere(&mut self, id: StudyId, reply: Reply<StudyRow>) {
        let store = self.shared.store.clone();
        let Some(claims) = store.claims() else { return };
        // A claim or an end on another server may move the study between
        // reading it and writing; each move is final or forward, so a few
        // rounds settle it.
        for _ in 0..3 {
            let row = match self.stored(store.get(id).await).await {
                Ok(Some(row)) => row,
                Ok(None) => return drop(reply.send(Err(not_found(id)))),
                Err(refused) => return drop(reply.send(Err(refused))),
            };
            if row.is_final() {
                return drop(reply.send(Err(finished(&row))));
            }
            if row.state == State::Queued {
                match self.end_cancelled(id, Fence::Queued).await {
                    Ok(()) => {
                        let row = self.stored(store.get(id).await).await;
                        return drop(reply.send(row.and_then(|row| row.ok_or_else(|| not_found(id)))));
                    }
                    Err(StoreError::Fenced(_)) => continue,
                    Err(e) => return drop(reply.send(Err(self.refused(e).await))),
                }
            }
            match self.stored(claims.request_cancel(id).await).await {
                Ok(true) => {
                    info!(study = id, "asked the server that runs the study to cancel it");
                    let bound = self.shared.cluster.as_ref().map_or(Duration::ZERO, |c| c.lease * 2) + CANCEL_WAIT;
                    tokio::spawn(await_final(store.clone(), id, bound, reply));
                    return;
                }
                Ok(false) => continue,
                Err(refused) => return drop(reply.send(Err(refused))),
            }
        }
        let _ = reply.send(Err(store_unavailable("the study kept changing state; try the cancel again")));
    }

    /// Stores the final state of a study that is not running, takes it out
    /// of the queue and tells its watchers.
    async fn end_unstarted(
        &mut self,
        id: StudyId,
        fence: Fence,
        outcome: Outcome,
        status: &Status,
    ) -> Result<(), StoreError> {
        let state = outcome.state();
        let time: Nanos = now();
        self.shared.store.finish(id, fence, outcome, time).await?;
        self.scheduler.remove(id);
        self.held.retain(|e| e.id != id);
        self.failing.remove(&id);
        if let Some(events) = self.live.remove(&id) {
            let _ =
                events.send(Event::State(v1::StateChange { state: state as i32, time: Some(record::timestamp(time)) }));
            let _ = events.send(Event::Error(Arc::new(error::to_rpc(status))));
        }
        Ok(())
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

    async fn finished(&mut self, id: StudyId, ended: Ended) {
        let Some(run) = self.running.remove(&id) else { return };
        self.claim_soon();
        if self.is_shared() && !matches!(ended, Ended::Final) {
            self.finished_elsewhere(run, ended).await;
        } else {
            self.finished_here(run, ended).await;
        }
        if self.stopping && self.running.is_empty() {
            for tx in self.stopped.drain(..) {
                let _ = tx.send(());
            }
        }
    }

    /// A run that ended with its study still this server's to keep: final,
    /// requeued for the next start, or held for a failing store.
    async fn finished_here(&mut self, run: Running, ended: Ended) {
        let id = run.entry.id;
        match ended {
            // With one server a run is fenced only if its study's row went
            // away under it (removed from the database by hand): nothing
            // more to run, as for a final state.
            Ended::Final | Ended::Lost => {
                self.failing.remove(&id);
                self.live.remove(&id);
                if !run.waiters.is_empty() {
                    let store = self.shared.store.clone();
                    let row = self.stored(store.get(id).await).await;
                    for waiter in run.waiters {
                        let _ = waiter.send(row.clone().and_then(|row| row.ok_or_else(|| not_found(id))));
                    }
                }
            }
            // It keeps its broadcast for the next start.
            Ended::Requeued => {
                for waiter in run.waiters {
                    let _ = waiter.send(Err(shutting_down()));
                }
            }
            Ended::StoreFailed(e, fence) => self.hold(run, e, fence).await,
        }
    }

    /// On a shared store, a run that stopped without a final state: the
    /// study is the database's again (requeued, taken over, or waiting for
    /// the store), so it loses its broadcast here; watchers follow it from
    /// the store, and cancels wait for whoever runs it next.
    async fn finished_elsewhere(&mut self, run: Running, ended: Ended) {
        let id = run.entry.id;
        self.live.remove(&id);
        if let Ended::StoreFailed(e, fence) = ended {
            warn!(study = id, error = %e, "the store failed during the run: the study goes back once it heals");
            self.store_failing().await;
            self.released.push((id, fence));
        }
        for waiter in run.waiters {
            if self.stopping {
                let _ = waiter.send(Err(shutting_down()));
            } else {
                self.cancel_elsewhere(id, waiter).await;
            }
        }
    }

    /// Holds a study whose run failed on the store until the store heals.
    async fn hold(&mut self, run: Running, e: StoreError, fence: Fence) {
        let id = run.entry.id;
        let error = e.to_string();
        warn!(study = id, error = %error, "the store failed during the run: the study waits for it");
        self.store_failing().await;
        let failing =
            self.failing.entry(id).or_insert_with(|| Failing { since: Instant::now(), error: String::new(), fence });
        failing.error = error;
        failing.fence = fence;
        for waiter in run.waiters {
            let _ = waiter.send(Err(store_unavailable(&failing.error)));
        }
        if self.stopping {
            // Stored as RUNNING, it is requeued at the next start.
            return;
        }
        // An update in place, which a full disk usually still takes; if not,
        // the next start stores it (a restart requeues RUNNING studies too).
        if let Err(e) = self.shared.store.requeue(id, fence).await {
            warn!(study = id, error = %e, "could not store the held study as queued");
        }
        if let Some(events) = self.live.get(&id) {
            let _ = events.send(Event::State(v1::StateChange {
                state: State::Queued as i32,
                time: Some(record::timestamp(now())),
            }));
        }
        self.held.push(run.entry);
    }

    /// `result`, with a store error also marking the store as failing.
    async fn stored<T>(&mut self, result: Result<T, StoreError>) -> Result<T, Status> {
        match result {
            Ok(value) => Ok(value),
            Err(e) => Err(self.refused(e).await),
        }
    }

    /// The refusal a store error causes; the store is marked as failing.
    async fn refused(&mut self, e: StoreError) -> Status {
        self.store_failing().await;
        store_failed(e)
    }

    /// Stops starting studies, reports NOT_SERVING and schedules a probe.
    async fn store_failing(&mut self) {
        if self.store_ok {
            warn!("the store is failing: no study starts until it takes writes again");
            self.store_ok = false;
            self.health.set(false).await;
        }
        if self.probe_at.is_none() {
            self.probe_at = Some(Instant::now() + self.backoff.wait());
        }
    }

    /// Fails the studies held past the retry period, then asks the store
    /// whether it takes writes; if it does, the held studies go back in the
    /// queue, else the next probe waits longer.
    async fn probe(&mut self) {
        self.probe_at = None;
        self.give_up_expired().await;
        match self.shared.store.probe().await {
            Ok(()) => {
                info!(held = self.held.len(), "the store takes writes again: held studies go back in the queue");
                self.store_ok = true;
                self.backoff.reset();
                if !self.stopping {
                    self.health.set(true).await;
                }
                for entry in self.held.drain(..) {
                    self.scheduler.push(entry);
                }
                self.give_back_released().await;
                self.claim_soon();
            }
            Err(e) => {
                warn!(error = %e, held = self.held.len(), "the store still fails");
                self.probe_at = Some(Instant::now() + self.backoff.wait());
            }
        }
    }

    async fn give_up_expired(&mut self) {
        let now = Instant::now();
        let expired: Vec<StudyId> = self
            .held
            .iter()
            .filter(|e| self.failing.get(&e.id).is_some_and(|f| f.expired(now, self.retry_for)))
            .map(|e| e.id)
            .collect();
        for id in expired {
            let message = format!(
                "the study store failed for longer than the retry period ({} s): {}",
                self.retry_for.as_secs_f64(),
                self.failing[&id].error
            );
            let status = error::status(Code::Internal, reason::STORE_FAILED, message);
            let (fence, outcome) = (self.failing[&id].fence, Outcome::Failed(error::to_rpc(&status).encode_to_vec()));
            match self.end_unstarted(id, fence, outcome, &status).await {
                Ok(()) => warn!(study = id, "failed: the store did not heal within the retry period"),
                // Still held: the next probe tries again.
                Err(e) => self.failing.get_mut(&id).into_iter().for_each(|f| f.error = e.to_string()),
            }
        }
    }

    /// On a shared store that healed: the studies whose runs failed on it
    /// go back to the queue now rather than when their leases run out. One
    /// that another server has taken over meanwhile is fenced: nothing to do.
    async fn give_back_released(&mut self) {
        for (id, fence) in std::mem::take(&mut self.released) {
            match self.shared.store.requeue(id, fence).await {
                Ok(()) => info!(study = id, "back in the queue after the store healed"),
                Err(StoreError::Fenced(_)) => {}
                Err(e) => warn!(study = id, error = %e, "could not requeue; its lease runs out instead"),
            }
        }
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

/// How long a cancel waits for another server to store the study
/// cancelled, beyond two leases (the holder renews within one; a dead
/// holder's study is claimed after one, and stops at its first window).
const CANCEL_WAIT: Duration = Duration::from_secs(30);

fn cancel_status() -> Status {
    error::status(Code::Cancelled, reason::CANCELLED, "cancelled before it started")
}

fn cancelled_unstarted() -> Outcome {
    Outcome::Cancelled(error::to_rpc(&cancel_status()).encode_to_vec())
}

/// The refusal to cancel a study that has ended.
fn finished(row: &StudyRow) -> Status {
    error::status(
        Code::FailedPrecondition,
        reason::STUDY_FINISHED,
        format!("{} has already finished ({})", record::name(row.id), row.state.as_str_name()),
    )
}

/// Answers a cancel once the study's holder on another server has stored
/// its final state (or after `bound`: the cancel stays recorded for it).
async fn await_final(store: Arc<dyn crate::store::Store>, id: StudyId, bound: Duration, reply: Reply<StudyRow>) {
    let deadline = Instant::now() + bound;
    loop {
        match store.get(id).await {
            Ok(Some(row)) if row.is_final() => return drop(reply.send(Ok(row))),
            Ok(Some(_)) => {}
            Ok(None) => return drop(reply.send(Err(not_found(id)))),
            Err(e) => return drop(reply.send(Err(store_failed(e)))),
        }
        if Instant::now() >= deadline {
            let message = format!(
                "{} is still running on another server after {} s; the cancel is recorded and it stops at its \
                 holder's next renewal",
                record::name(id),
                bound.as_secs()
            );
            return drop(reply.send(Err(Status::deadline_exceeded(message))));
        }
        tokio::time::sleep(CANCEL_POLL).await;
    }
}
