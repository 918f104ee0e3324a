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

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use prost::Message;
use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use tokio::sync::{mpsc, oneshot};
use tonic::{Code, Status};
use tracing::info;

use crate::Shared;
use crate::live::{self, Event};
use crate::record::{self, now};
use crate::runner::{self, Run};
use crate::scheduler::{Entry, Scheduler};
use crate::status::{not_found, shutting_down, store_failed};
use crate::store::{NewStudy, Outcome, StoreError, StudyId, StudyRow};

type Reply<T> = oneshot::Sender<Result<T, Status>>;

pub enum Command {
    Create {
        new: NewStudy,
        /// Samples × reported steps, for the per-owner work limit.
        sample_steps: u64,
        reply: Reply<StudyRow>,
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
    /// From a runner: its study has stopped and the store says how.
    Finished {
        id: StudyId,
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
}

impl QueueHandle {
    async fn call<T>(&self, make: impl FnOnce(oneshot::Sender<T>) -> Command) -> Result<T, Status> {
        let (reply, answer) = oneshot::channel();
        self.tx.send(make(reply)).await.map_err(|_| shutting_down())?;
        answer.await.map_err(|_| shutting_down())
    }

    pub async fn create(&self, new: NewStudy, sample_steps: u64) -> Result<StudyRow, Status> {
        self.call(|reply| Command::Create { new, sample_steps, reply }).await?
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

    /// Returns once every running study has stopped and is stored.
    pub async fn shutdown(&self) {
        let _ = self.call(|reply| Command::Shutdown { reply }).await;
    }
}

struct Running {
    owner: String,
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
}

/// Rebuilds the queue from the store and starts its task. Studies that were
/// running when the server last stopped go back in the queue: they rerun from
/// step 0 (their stored windows are verified, not sent again).
pub async fn start(shared: Arc<Shared>, max_running: usize) -> Result<QueueHandle, StoreError> {
    let mut scheduler = Scheduler::default();
    let mut live = HashMap::new();
    for row in shared.store.unfinished().await? {
        if row.state == State::Running {
            shared.store.requeue(row.id).await?;
            info!(study = row.id, steps_done = row.steps_done, "requeued: it was running when the server stopped");
        }
        let sample_steps = record::sample_steps(&row);
        scheduler.push(Entry { id: row.id, owner: row.owner, priority: row.priority, sample_steps });
        live.insert(row.id, live::channel());
    }
    let (tx, rx) = mpsc::channel(256);
    let queue = Queue {
        shared,
        tx: tx.downgrade(),
        max_running: max_running.max(1),
        scheduler,
        running: HashMap::new(),
        live,
        stopping: false,
        stopped: Vec::new(),
    };
    tokio::spawn(queue.run(rx));
    Ok(QueueHandle { tx })
}

impl Queue {
    async fn run(mut self, mut rx: mpsc::Receiver<Command>) {
        self.schedule();
        while let Some(command) = rx.recv().await {
            self.handle(command).await;
            self.schedule();
        }
    }

    async fn handle(&mut self, command: Command) {
        match command {
            Command::Create { new, sample_steps, reply } => {
                let _ = reply.send(self.create(new, sample_steps).await);
            }
            Command::Cancel { id, reply } => self.cancel(id, reply).await,
            Command::Delete { id, reply } => {
                let _ = reply.send(self.delete(id).await);
            }
            Command::Subscribe { id, reply } => {
                let _ = reply.send(self.live.get(&id).map(|tx| tx.subscribe()));
            }
            Command::Finished { id } => self.finished(id).await,
            Command::Shutdown { reply } => self.shutdown(reply),
        }
    }

    /// Starts queued studies while there are free slots.
    fn schedule(&mut self) {
        while !self.stopping && self.running.len() < self.max_running {
            let Some(done) = self.tx.upgrade() else { return };
            let per_owner = self.shared.limits.max_running_per_owner;
            let running = &self.running;
            let may_start =
                |owner: &str| per_owner == 0 || running.values().filter(|r| r.owner == owner).count() < per_owner;
            let Some(entry) = self.scheduler.pop(may_start) else { return };
            let cancel = Arc::new(AtomicBool::new(false));
            let events = self.live.entry(entry.id).or_insert_with(live::channel).clone();
            info!(study = entry.id, owner = %entry.owner, priority = entry.priority, "starting");
            runner::spawn(Run { id: entry.id, shared: self.shared.clone(), cancel: cancel.clone(), events, done });
            self.running.insert(entry.id, Running { owner: entry.owner, cancel, waiters: Vec::new() });
        }
    }

    async fn create(&mut self, new: NewStudy, sample_steps: u64) -> Result<StudyRow, Status> {
        if self.stopping {
            return Err(shutting_down());
        }
        let store = &self.shared.store;
        if !new.request_id.is_empty()
            && let Some(row) = store.by_request_id(&new.request_id).await.map_err(store_failed)?
        {
            if row.owner == new.owner && row.priority == new.priority && row.spec == new.spec {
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
        if self.scheduler.queued_by(&new.owner) >= limit {
            return Err(error::status(
                Code::ResourceExhausted,
                reason::QUEUE_FULL,
                format!("owner {:?} already has {limit} queued studies (the limit); wait for some to start", new.owner),
            ));
        }
        let work = self.shared.limits.max_queued_sample_steps_per_owner;
        let queued = self.scheduler.queued_sample_steps_by(&new.owner);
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
        let row = store.insert(new).await.map_err(store_failed)?;
        info!(study = row.id, owner = %row.owner, priority = row.priority, "queued");
        self.live.insert(row.id, live::channel());
        self.scheduler.push(Entry { id: row.id, owner: row.owner.clone(), priority: row.priority, sample_steps });
        Ok(row)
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
        let _ = reply.send(self.cancel_queued(id).await);
    }

    async fn cancel_queued(&mut self, id: StudyId) -> Result<StudyRow, Status> {
        let store = &self.shared.store;
        let row = store.get(id).await.map_err(store_failed)?.ok_or_else(|| not_found(id))?;
        if row.is_final() || !self.scheduler.remove(id) {
            return Err(error::status(
                Code::FailedPrecondition,
                reason::STUDY_FINISHED,
                format!("{} has already finished ({})", record::name(id), row.state.as_str_name()),
            ));
        }
        let rpc = error::to_rpc(&error::status(Code::Cancelled, reason::CANCELLED, "cancelled before it started"));
        let time = now();
        store.finish(id, Outcome::Cancelled(rpc.encode_to_vec()), time).await.map_err(store_failed)?;
        info!(study = id, "cancelled while queued");
        if let Some(events) = self.live.remove(&id) {
            let _ = events.send(Event::State(v1::StateChange {
                state: State::Cancelled as i32,
                time: Some(record::timestamp(time)),
            }));
            let _ = events.send(Event::Error(Arc::new(rpc)));
        }
        store.get(id).await.map_err(store_failed)?.ok_or_else(|| not_found(id))
    }

    async fn delete(&mut self, id: StudyId) -> Result<(), Status> {
        let store = &self.shared.store;
        let row = store.get(id).await.map_err(store_failed)?.ok_or_else(|| not_found(id))?;
        if !row.is_final() || self.running.contains_key(&id) {
            return Err(error::status(
                Code::FailedPrecondition,
                reason::STUDY_NOT_FINISHED,
                format!("{} is {}; cancel it first", record::name(id), row.state.as_str_name()),
            ));
        }
        store.delete(id).await.map_err(store_failed)?;
        info!(study = id, "deleted");
        Ok(())
    }

    async fn finished(&mut self, id: StudyId) {
        let Some(run) = self.running.remove(&id) else { return };
        let row = self.shared.store.get(id).await;
        if !matches!(&row, Ok(Some(r)) if r.state == State::Queued) {
            // Finished for good (a requeued study keeps its channel for the next start).
            self.live.remove(&id);
        }
        for waiter in run.waiters {
            let answer = match &row {
                Ok(Some(r)) if r.is_final() => Ok(r.clone()),
                Ok(Some(_)) => Err(shutting_down()),
                Ok(None) => Err(not_found(id)),
                Err(e) => Err(error::status(Code::Internal, reason::STORE_FAILED, e.to_string())),
            };
            let _ = waiter.send(answer);
        }
        if self.stopping && self.running.is_empty() {
            for tx in self.stopped.drain(..) {
                let _ = tx.send(());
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
