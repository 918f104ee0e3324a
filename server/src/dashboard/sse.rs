//! A running study, live in the browser: Server-Sent Events fed by the
//! same watch as a gRPC `WatchStudy` ([`crate::follow::open`]), so the page
//! gets every step once, in order, from the store and then from the
//! study's broadcast, and a slow page costs only itself.
//!
//! Each window is folded into the page's buckets ([`super::columns`]) and
//! sent as the buckets it touched, from the last one the page already has
//! (which it replaces) on: the page appends, it never reloads. Windows
//! that come faster than [`BATCH`] apart are sent together: a person reads
//! a few updates a second, and every event a page gets wakes the server
//! and the browser, which on a shared machine takes time from the study.
//! Every event carries the next step as its id, so a browser that
//! reconnects on its own (EventSource does, with `Last-Event-ID`) resumes
//! where it was, from the start of that step's bucket.
//!
//! Events: `state` (`{state}`), `window` (columns), `progress`
//! (`{steps_done, total_steps}`), then `summary` (`summary.json`) or
//! `error` (`{error}`) and `end`; a comment every [`PING`] keeps proxies
//! from closing a quiet stream and tells the server when a page has gone.
//! A study run until precise adds `pilot` (its pilot's columns, folded and
//! batched as the windows are: a live preview, never stored, so a page
//! opened after the pilot has none) and `precision` (what each check point
//! found, per series), before its final windows.

use std::collections::HashMap;
use std::time::Duration;

use tokio::time::Instant;

use http_body_util::{BodyExt, StreamBody};
use hyper::body::{Bytes, Frame};
use hyper::header::HeaderMap;
use hyper::{Response, StatusCode};
use rmuq_proto::v1::{self, State, watch_study_response::Event as Out};
use serde::Serialize;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;

use super::api::{self, state_name};
use super::columns::Columns;
use super::reply::{self, Reply};
use super::{Dashboard, stored};
use crate::follow;
use crate::identity::{Caller, readable};
use crate::store::StudyId;

/// How often a quiet stream sends a comment.
pub const PING: Duration = Duration::from_secs(15);

/// Least time between two window events of one page; the windows between
/// are folded into the next.
pub const BATCH: Duration = Duration::from_millis(250);

type Sink = mpsc::Sender<Result<Frame<Bytes>, reply::BodyError>>;

/// `GET /api/studies/ID/events?metric=NAME&every=K&from=STEP`.
pub async fn events(
    dashboard: &Dashboard,
    caller: &Caller,
    id: StudyId,
    query: &HashMap<String, String>,
    headers: &HeaderMap,
) -> Reply {
    let row = match readable(dashboard.store.as_ref(), &dashboard.access, caller, id).await {
        Ok(row) => row,
        Err(status) => return reply::refused(&status),
    };
    let label = dashboard.labels.of(&row);
    let index = match api::metric_index(&label, query.get("metric")) {
        Ok(index) => index,
        Err(refused) => return refused,
    };
    let most = row.total_steps.max(1);
    let every = match query.get("every").map(|k| k.parse::<u64>()) {
        None => 1,
        Some(Ok(k)) if (1..=most).contains(&k) => k,
        Some(_) => return reply::refused_with(StatusCode::BAD_REQUEST, &format!("every must be in 1..={most}")),
    };
    let resume = headers.get("last-event-id").and_then(|v| v.to_str().ok()).or(query.get("from").map(String::as_str));
    let from = match resume.map(str::parse::<u64>) {
        None => 0,
        Some(Ok(step)) => step / every * every,
        Some(Err(_)) => return reply::refused_with(StatusCode::BAD_REQUEST, "from must be a step number"),
    };
    let opened = async {
        let permit = follow::permit(&dashboard.watchers, dashboard.limits.max_watchers)?;
        let settings = follow::Settings {
            shutdown: dashboard.shutdown.clone(),
            max_message_bytes: dashboard.limits.max_message_bytes,
        };
        follow::open(&dashboard.queue, dashboard.store.clone(), id, from, settings, permit).await
    };
    let items = match opened.await {
        Ok(items) => items,
        Err(status) => return reply::refused(&status),
    };
    let (sink, frames) = mpsc::channel(8);
    let metric = &label.metrics[index];
    let live = Live::new(Columns::new(metric, index, every), Columns::new(metric, index, every));
    tokio::spawn(forward(items, sink, live));
    let body = StreamBody::new(ReceiverStream::new(frames)).boxed();
    let mut response = Response::new(body);
    reply::set(&mut response, hyper::header::CONTENT_TYPE, "text/event-stream");
    reply::secure(response)
}

/// One event in the stream's format.
fn event(name: &str, id: Option<u64>, data: &impl Serialize) -> Bytes {
    let data = serde_json::to_string(data).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"));
    let id = id.map_or(String::new(), |id| format!("id: {id}\n"));
    Bytes::from(format!("{id}event: {name}\ndata: {data}\n\n"))
}

/// Why forwarding stopped early.
struct Gone;

async fn send(sink: &Sink, bytes: Bytes) -> Result<(), Gone> {
    sink.send(Ok(Frame::data(bytes))).await.map_err(|_| Gone)
}

/// The buckets a page is sent: the study's own and, for a study run until
/// precise, its pilot's; each with the next step of the last event sent.
struct Live {
    columns: Columns,
    pilot: Columns,
    through: u64,
    pilot_through: u64,
}

impl Live {
    fn new(columns: Columns, pilot: Columns) -> Live {
        Live { columns, pilot, through: 0, pilot_through: 0 }
    }

    /// Whether buckets were folded in that no event has carried yet.
    fn waiting(&self) -> bool {
        let fresh = |c: &Columns, through: u64| !c.is_empty() && c.next_step > through;
        fresh(&self.columns, self.through) || fresh(&self.pilot, self.pilot_through)
    }

    /// Sends whatever was folded in since the last events.
    async fn flush(&mut self, sink: &Sink) -> Result<(), Gone> {
        send_columns(sink, "pilot", &mut self.pilot, &mut self.pilot_through).await?;
        send_columns(sink, "window", &mut self.columns, &mut self.through).await
    }
}

/// Turns the watch's items into events until the study ends or the page goes.
async fn forward(mut items: mpsc::Receiver<follow::Item>, sink: Sink, mut live: Live) {
    let mut ping = tokio::time::interval(PING);
    ping.tick().await;
    // Buckets folded in but not sent yet wait until `due`.
    let mut due: Option<Instant> = None;
    let mut sent: Option<Instant> = None;
    loop {
        let item = tokio::select! {
            item = items.recv() => item,
            _ = ping.tick() => match send(&sink, Bytes::from_static(b": ping\n\n")).await {
                Ok(()) => continue,
                Err(Gone) => return,
            },
            () = wait_until(due) => {
                due = None;
                sent = Some(Instant::now());
                match live.flush(&sink).await {
                    Ok(()) => continue,
                    Err(Gone) => return,
                }
            }
            () = sink.closed() => return,
        };
        let ended = match item {
            None => true,
            Some(Ok(message)) => match message.event {
                Some(Out::Window(window)) => match fold(&sink, window, &mut live.columns).await {
                    Ok(ended) => ended,
                    Err(Gone) => return,
                },
                Some(Out::PilotWindow(window)) => match fold(&sink, window, &mut live.pilot).await {
                    Ok(ended) => ended,
                    Err(Gone) => return,
                },
                Some(out) => {
                    // Whatever else comes is sent after the buckets before it.
                    due = None;
                    if live.flush(&sink).await.is_err() {
                        return;
                    }
                    match relay(&sink, out).await {
                        Ok(ended) => ended,
                        Err(Gone) => return,
                    }
                }
                None => false,
            },
            Some(Err(status)) => {
                let _ = send(&sink, event("error", None, &serde_json::json!({ "error": status.message() }))).await;
                true
            }
        };
        if !ended && live.waiting() {
            due = due.or_else(|| Some(sent.map_or_else(Instant::now, |at| at + BATCH)));
        }
        if ended {
            let _ = live.flush(&sink).await;
            let _ = send(&sink, event("end", None, &serde_json::json!({}))).await;
            return;
        }
    }
}

/// Waits until `due`, or forever when nothing waits to be sent.
async fn wait_until(due: Option<Instant>) {
    match due {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}

/// Folds a window into the page's buckets; true if it could not be read
/// (the error is sent, and the stream ends).
async fn fold(sink: &Sink, window: v1::Window, columns: &mut Columns) -> Result<bool, Gone> {
    match stored::from_pb(window) {
        Ok(window) => {
            window.steps.iter().for_each(|s| columns.push(s));
            Ok(false)
        }
        Err(status) => {
            send(sink, event("error", None, &serde_json::json!({ "error": status.message() }))).await?;
            Ok(true)
        }
    }
}

/// Sends the buckets folded in since the last `name` event, if steps came
/// after `through` (the next step of the last one sent). Only the study's
/// own windows give the event its id: a pilot's steps are no place to resume.
async fn send_columns(sink: &Sink, name: &str, columns: &mut Columns, through: &mut u64) -> Result<(), Gone> {
    if !columns.is_empty() && columns.next_step > *through {
        let id = (name == "window").then_some(columns.next_step);
        send(sink, event(name, id, columns)).await?;
        *through = columns.next_step;
        columns.keep_last();
    }
    Ok(())
}

/// Sends one watch event; true once it was the study's last.
async fn relay(sink: &Sink, out: Out) -> Result<bool, Gone> {
    let state = |s: i32| state_name(State::try_from(s).unwrap_or(State::Unspecified));
    match out {
        Out::Snapshot(record) => {
            let data = serde_json::json!({ "state": state(record.state), "steps_done": record.steps_done });
            send(sink, event("state", None, &data)).await?;
        }
        Out::StateChange(change) => {
            send(sink, event("state", None, &serde_json::json!({ "state": state(change.state) }))).await?;
        }
        Out::Progress(p) => {
            let data = serde_json::json!({ "steps_done": p.steps_done, "total_steps": p.total_steps });
            send(sink, event("progress", None, &data)).await?;
        }
        // Folded into the buckets by the caller.
        Out::Window(_) => {}
        Out::Summary(summary) => {
            let summary = rmuq::RunSummary::try_from(summary).ok();
            send(sink, event("summary", None, &summary)).await?;
            return Ok(true);
        }
        Out::Error(status) => {
            send(sink, event("error", None, &serde_json::json!({ "error": status.message }))).await?;
            return Ok(true);
        }
        // Folded into the pilot's buckets by the caller.
        Out::PilotWindow(_) => {}
        Out::PrecisionCheck(check) => {
            send(sink, event("precision", None, &serde_json::json!({ "series": check_series(&check) }))).await?;
        }
    }
    Ok(false)
}

/// A check point's findings per series, as the page shows them: `level` is
/// the confidence of each check's intervals, the study's confidence spent
/// over the `checks` of the grid (docs/model.md, "Run until precise").
fn check_series(check: &v1::PrecisionCheck) -> Vec<serde_json::Value> {
    let name = |s: i32| {
        let series = v1::Series::try_from(s).unwrap_or(v1::Series::Unspecified);
        series.as_str_name().trim_start_matches("SERIES_").to_ascii_lowercase()
    };
    check
        .series
        .iter()
        .map(|s| {
            serde_json::json!({
                "series": name(s.series), "samples": s.samples, "reached": s.reached,
                "budget_stopped": s.budget_stopped, "check": s.check, "checks": s.checks, "level": s.level,
                "worst_step": s.worst_step, "worst_t": s.worst_t, "metric": s.metric, "statistic": s.statistic,
                "estimate": s.estimate, "half_width": s.half_width, "target": s.target,
            })
        })
        .collect()
}
