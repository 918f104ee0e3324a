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
    tokio::spawn(forward(items, sink, Columns::new(&label.metrics[index], index, every)));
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

/// Turns the watch's items into events until the study ends or the page goes.
async fn forward(mut items: mpsc::Receiver<follow::Item>, sink: Sink, mut columns: Columns) {
    let mut ping = tokio::time::interval(PING);
    ping.tick().await;
    // Buckets folded in but not sent yet wait until `due`.
    let mut due: Option<Instant> = None;
    let mut sent: Option<Instant> = None;
    let mut through = 0;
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
                match send_columns(&sink, &mut columns, &mut through).await {
                    Ok(()) => continue,
                    Err(Gone) => return,
                }
            }
            () = sink.closed() => return,
        };
        let ended = match item {
            None => true,
            Some(Ok(message)) => match message.event {
                Some(Out::Window(window)) => match fold(&sink, window, &mut columns).await {
                    Ok(true) => true,
                    Ok(false) => {
                        due = due.or_else(|| Some(sent.map_or_else(Instant::now, |at| at + BATCH)));
                        false
                    }
                    Err(Gone) => return,
                },
                Some(out) => {
                    // Whatever else comes is sent after the buckets before it.
                    due = None;
                    if send_columns(&sink, &mut columns, &mut through).await.is_err() {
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
        if ended {
            let _ = send_columns(&sink, &mut columns, &mut through).await;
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

/// Sends the buckets folded in since the last window event, if steps came
/// after `through` (the next step of the last one sent).
async fn send_columns(sink: &Sink, columns: &mut Columns, through: &mut u64) -> Result<(), Gone> {
    if !columns.is_empty() && columns.next_step > *through {
        send(sink, event("window", Some(columns.next_step), columns)).await?;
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
        // A study run until precise previews its pilot; the page draws only
        // the final statistics, which the window events carry afterwards.
        Out::PilotWindow(_) => {}
        Out::PrecisionCheck(check) => {
            let series: Vec<_> = check
                .series
                .iter()
                .map(|s| {
                    serde_json::json!({
                        "samples": s.samples, "reached": s.reached, "budget_stopped": s.budget_stopped,
                        "half_width": s.half_width, "target": s.target, "worst_t": s.worst_t,
                    })
                })
                .collect();
            send(sink, event("precision", None, &serde_json::json!({ "series": series }))).await?;
        }
    }
    Ok(false)
}
