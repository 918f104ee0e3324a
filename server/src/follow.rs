//! Following a study for a watcher (a gRPC WatchStudy stream, a dashboard
//! page): one task per watcher, reading at its client's pace.
//!
//! A watcher subscribes to the study's broadcast *before* it reads the
//! store, so every window is either already stored when it looks or arrives
//! on the broadcast afterwards (runners store before they broadcast). It
//! keeps `next`, the first step it has not sent, and sends each step exactly
//! once: stored windows are replayed from `from_step`, live windows that end
//! before `next` are skipped, and whenever the broadcast cannot vouch for
//! continuity (the watcher lagged and events were dropped, or a window
//! starts after `next`) it catches up from the store again. That is how a
//! slow client costs only itself, and how a resumed watch has no gap and no
//! duplicate, across restarts too, since windows are step ranges covering
//! every series of the study.
//!
//! On a store that several servers share, a study may run on another
//! server, with no broadcast here: the watcher then reads the store again
//! every [`POLL`], so a window computed elsewhere reaches it at most that
//! long (plus a query) after it is stored, by the same replay rule. A study
//! run until precise there also has its last check point in the store,
//! which the watcher sends when it is new; the pilot's previews are the
//! holder's alone.

use std::sync::Arc;

use prost::Message;
use rmuq_proto::v1::{self, State, watch_study_response::Event as Out};
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::{OwnedSemaphorePermit, mpsc, watch};
use tonic::Status;
use tracing::{Instrument, debug, info_span};

use crate::live::{self, Event};
use crate::record::{self, timestamp};
use crate::status::{not_found, shutting_down, store_failed};
use crate::store::{Nanos, Store, StudyId, StudyRow};

/// Room a window message needs besides its steps: the response's event tag
/// and length, `computed_at`, `total_steps` and the length prefixes.
const ENVELOPE_BYTES: usize = 64;
/// Stored windows read per query while replaying.
const REPLAY_BATCH: u32 = 16;
/// How often a watcher of a study running on another server reads the store.
pub const POLL: std::time::Duration = std::time::Duration::from_millis(250);

pub type Item = Result<v1::WatchStudyResponse, Status>;

pub struct Watcher {
    pub id: StudyId,
    pub from_step: u64,
    pub store: Arc<dyn Store>,
    pub shutdown: watch::Receiver<bool>,
    /// Held for the life of the stream (the concurrent-watcher limit).
    pub permit: OwnedSemaphorePermit,
    /// The largest message the stream may send (the server's `max_message_bytes`).
    pub max_message_bytes: usize,
    /// Whether the store is shared with other servers: a study without a
    /// broadcast here may be running on one of them, so it is polled.
    pub shared: bool,
}

/// Why [`Stream::follow_live`] handed back.
enum Followed {
    /// The study's last event was sent.
    Ended,
    /// Events were missed: catch up from the store.
    CatchUp,
    /// The broadcast ended without a last event (the run stopped here).
    Closed,
}

enum Stop {
    /// The client went away.
    Gone,
    /// End the stream with this status.
    Fail(Status),
}

/// Opens a watch of study `id` from `from_step` on, holding `permit`: the
/// broadcast is subscribed first, then the study read, so that whatever is
/// broadcast afterwards is received and whatever was before is in the
/// store (every front end that follows a study starts it here).
pub async fn open(
    queue: &crate::run::queue::QueueHandle,
    store: Arc<dyn Store>,
    id: StudyId,
    from_step: u64,
    settings: Settings,
    permit: OwnedSemaphorePermit,
) -> Result<mpsc::Receiver<Item>, Status> {
    let live = queue.subscribe(id).await?;
    let row = store.get(id).await.map_err(store_failed)?.ok_or_else(|| not_found(id))?;
    let shared = store.claims().is_some();
    let watcher = Watcher {
        id,
        from_step,
        store,
        shutdown: settings.shutdown,
        permit,
        max_message_bytes: settings.max_message_bytes,
        shared,
    };
    Ok(spawn(watcher, live, row))
}

/// A place under the limit of `max` open watch streams (`permits`), or RESOURCE_EXHAUSTED.
pub fn permit(permits: &Arc<tokio::sync::Semaphore>, max: usize) -> Result<OwnedSemaphorePermit, Status> {
    permits.clone().try_acquire_owned().map_err(|_| {
        rmuq_proto::error::status(
            tonic::Code::ResourceExhausted,
            rmuq_proto::error::reason::TOO_MANY_WATCHERS,
            format!("the server already serves {max} watch streams (the limit); retry later"),
        )
    })
}

/// What every watch of one server shares.
#[derive(Clone)]
pub struct Settings {
    pub shutdown: watch::Receiver<bool>,
    /// The largest message a stream may send (the server's `max_message_bytes`).
    pub max_message_bytes: usize,
}

/// Starts the stream's task. `live` was subscribed before `row` was read.
pub fn spawn(watcher: Watcher, live: Option<live::Subscription>, row: StudyRow) -> mpsc::Receiver<Item> {
    let (tx, rx) = mpsc::channel(4);
    let span = info_span!("watch", study = watcher.id, from_step = watcher.from_step);
    tokio::spawn(
        async move {
            let mut stream = Stream { w: watcher, out: tx };
            match stream.follow(live, row).await {
                Ok(()) => debug!("watch ended"),
                Err(Stop::Gone) => debug!("watcher left"),
                Err(Stop::Fail(status)) => {
                    debug!(status = %status.message(), "watch failed");
                    let _ = stream.out.try_send(Err(status));
                }
            }
            drop(stream.w.permit);
        }
        .instrument(span),
    );
    rx
}

struct Stream {
    w: Watcher,
    out: mpsc::Sender<Item>,
}

impl Stream {
    async fn follow(&mut self, live: Option<live::Subscription>, mut row: StudyRow) -> Result<(), Stop> {
        self.send(Out::Snapshot(record::record(&row))).await?;
        let mut live = match live {
            Some(subscription) => {
                for check in subscription.checks_so_far {
                    self.send(Out::PrecisionCheck((*check).clone())).await?;
                }
                Some(subscription.events)
            }
            None => None,
        };
        let mut next = self.w.from_step;
        let mut state = row.state;
        // The last check point sent from the store (a study run until precise on another server).
        let mut checked = 0;
        loop {
            next = self.replay(next).await?;
            if row.is_final() {
                return self.send_end(&row).await;
            }
            match live.as_mut() {
                Some(rx) => match self.follow_live(rx, &mut next, &mut state).await? {
                    Followed::Ended => return Ok(()),
                    Followed::CatchUp => {}
                    Followed::Closed => live = None,
                },
                None if self.w.shared => self.pause(POLL).await?,
                // Unfinished without a broadcast: its runner stopped for a shutdown.
                None => return Err(Stop::Fail(shutting_down())),
            }
            row = self
                .w
                .store
                .get(self.w.id)
                .await
                .map_err(|e| Stop::Fail(store_failed(e)))?
                .ok_or_else(|| Stop::Fail(not_found(self.w.id)))?;
            if live.is_none() && state == State::Running {
                self.stored_check(&mut checked).await?;
            }
            if row.state != state {
                state = row.state;
                let time = row.end_time.or(row.start_time).map(timestamp);
                self.send(Out::StateChange(v1::StateChange { state: state as i32, time })).await?;
            }
        }
    }

    /// Sends the check point that the holder on another server recorded,
    /// if it is later than check `checked` (after a takeover the new holder
    /// records the same checks again from the first).
    async fn stored_check(&mut self, checked: &mut u64) -> Result<(), Stop> {
        let Some(parts) = self.w.store.parts() else { return Ok(()) };
        let Some(body) = parts.last_check(self.w.id).await.map_err(|e| Stop::Fail(store_failed(e)))? else {
            return Ok(());
        };
        let Ok(check) = v1::PrecisionCheck::decode(body.as_slice()) else { return Ok(()) };
        let index = check.series.iter().map(|s| s.check).max().unwrap_or(0);
        if index > *checked {
            *checked = index;
            self.send(Out::PrecisionCheck(check)).await?;
        }
        Ok(())
    }

    /// Waits `period`, unless the server stops or the client leaves first.
    async fn pause(&mut self, period: std::time::Duration) -> Result<(), Stop> {
        tokio::select! {
            () = tokio::time::sleep(period) => Ok(()),
            _ = self.w.shutdown.wait_for(|stop| *stop) => Err(Stop::Fail(shutting_down())),
            _ = self.out.closed() => Err(Stop::Gone),
        }
    }

    /// Sends the broadcast's events from `next` on, until the study ends or
    /// the broadcast can no longer vouch for continuity.
    async fn follow_live(
        &mut self,
        rx: &mut live::Receiver,
        next: &mut u64,
        state: &mut State,
    ) -> Result<Followed, Stop> {
        loop {
            let event = tokio::select! {
                event = rx.recv() => event,
                _ = self.w.shutdown.wait_for(|stop| *stop) => return Err(Stop::Fail(shutting_down())),
                _ = self.out.closed() => return Err(Stop::Gone),
            };
            match event {
                Ok(Event::Window(window, computed)) => {
                    let (first, end) = span(&window);
                    if end <= *next {
                        continue;
                    }
                    if first > *next {
                        return Ok(Followed::CatchUp);
                    }
                    self.send_window(&window, *next, Some(computed)).await?;
                    *next = end;
                }
                Ok(Event::Progress(p)) => self.send(Out::Progress(p)).await?,
                // Previews of a run until precise: sent as they come, whatever `next` is.
                Ok(Event::Pilot(window)) => {
                    for piece in pieces(&window, 0, self.w.max_message_bytes) {
                        self.send(Out::PilotWindow(piece)).await?;
                    }
                }
                Ok(Event::Check(check)) => self.send(Out::PrecisionCheck((*check).clone())).await?,
                Ok(Event::State(change)) => {
                    *state = State::try_from(change.state).unwrap_or(*state);
                    self.send(Out::StateChange(change)).await?;
                }
                Ok(Event::Summary(summary)) => {
                    self.send(Out::Summary((*summary).clone())).await?;
                    return Ok(Followed::Ended);
                }
                Ok(Event::Error(status)) => {
                    self.send(Out::Error((*status).clone())).await?;
                    return Ok(Followed::Ended);
                }
                Err(RecvError::Lagged(skipped)) => {
                    debug!(skipped, "lagged; catching up from the store");
                    return Ok(Followed::CatchUp);
                }
                Err(RecvError::Closed) => return Ok(Followed::Closed),
            }
        }
    }

    /// Sends the stored windows from `next` on; returns the new `next`.
    async fn replay(&mut self, mut next: u64) -> Result<u64, Stop> {
        loop {
            let stored =
                self.w.store.windows(self.w.id, next, REPLAY_BATCH).await.map_err(|e| Stop::Fail(store_failed(e)))?;
            if stored.is_empty() {
                return Ok(next);
            }
            for s in stored {
                let window = v1::Window::decode(s.body.as_slice())
                    .map_err(|e| Stop::Fail(Status::internal(format!("a stored window does not decode: {e}"))))?;
                self.send_window(&window, next, None).await?;
                next = next.max(s.end_step);
            }
        }
    }

    /// The last event of a finished study, from its stored record.
    async fn send_end(&mut self, row: &StudyRow) -> Result<(), Stop> {
        let end = match (&row.summary, &row.error) {
            (Some(summary), _) => v1::Summary::decode(summary.as_slice()).map(Out::Summary).ok(),
            (None, Some(error)) => tonic_types::pb::Status::decode(error.as_slice()).map(Out::Error).ok(),
            (None, None) => None,
        };
        match end {
            Some(end) => self.send(end).await,
            None => Err(Stop::Fail(Status::internal("the stored result of this study does not decode"))),
        }
    }

    /// Sends the steps of `window` from `next` on, in pieces small enough for one message;
    /// `computed` is when the engine finished a live window.
    async fn send_window(&mut self, window: &v1::Window, next: u64, computed: Option<Nanos>) -> Result<(), Stop> {
        for piece in pieces(window, next, self.w.max_message_bytes) {
            self.send_at(Out::Window(piece), computed).await?;
        }
        Ok(())
    }

    async fn send(&mut self, event: Out) -> Result<(), Stop> {
        self.send_at(event, None).await
    }

    async fn send_at(&mut self, event: Out, computed: Option<Nanos>) -> Result<(), Stop> {
        let item = Ok(v1::WatchStudyResponse { event: Some(event), computed_at: computed.map(timestamp) });
        tokio::select! {
            sent = self.out.send(item) => sent.map_err(|_| Stop::Gone),
            _ = self.w.shutdown.wait_for(|stop| *stop) => Err(Stop::Fail(shutting_down())),
        }
    }
}

/// The steps of `window` from `next` on, split into windows whose messages
/// fit in `max_message_bytes`. Split by encoded size, not by step count: a
/// step of the compare model is about 1.4 kB, of the nominal one about 0.5
/// kB, and the limit is the operator's. A single step always fits, since
/// validation bounds the encoded study and the limit is at least
/// [`crate::limits::MIN_MESSAGE_BYTES`].
pub fn pieces(window: &v1::Window, next: u64, max_message_bytes: usize) -> Vec<v1::Window> {
    let budget = max_message_bytes.saturating_sub(ENVELOPE_BYTES).max(1);
    let mut out = Vec::new();
    let mut piece = v1::Window { total_steps: window.total_steps, steps: Vec::new() };
    let mut bytes = 0;
    for step in window.steps.iter().filter(|s| s.step >= next) {
        let len = step.encoded_len();
        // A field of the window: its tag, its length prefix and its bytes.
        let field = 1 + prost::length_delimiter_len(len) + len;
        if !piece.steps.is_empty() && bytes + field > budget {
            out.push(std::mem::replace(&mut piece, v1::Window { total_steps: window.total_steps, steps: Vec::new() }));
            bytes = 0;
        }
        bytes += field;
        piece.steps.push(step.clone());
    }
    if !piece.steps.is_empty() {
        out.push(piece);
    }
    out
}

/// First and one-past-last step of a non-empty window.
fn span(window: &v1::Window) -> (u64, u64) {
    let first = window.steps.first().map_or(0, |s| s.step);
    let end = window.steps.last().map_or(0, |s| s.step + 1);
    (first, end)
}
