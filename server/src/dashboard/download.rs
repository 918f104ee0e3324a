//! The files of a study, as the command line writes them: `stats.csv`
//! (every step, series and metric, through the same writer as `rmuq run`,
//! so the same bytes), `schedule.csv` (the dispersions, when the windows
//! carry them) and `summary.json` (once it succeeded). A long study's CSV
//! is tens of megabytes, so it is streamed window by window as the store
//! gives them. The server draws no figures: `rmuq plot ID` draws them from
//! the same study, and the pages can save their charts as PNG.

use http_body_util::{BodyExt, StreamBody};
use hyper::StatusCode;
use hyper::body::{Bytes, Frame};
use rmuq::report;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;

use super::reply::{self, Reply};
use super::{Dashboard, stored};
use crate::identity::{Caller, readable};
use crate::record;
use crate::store::{Store, StudyId};

type Chunks = mpsc::Sender<Result<Frame<Bytes>, reply::BodyError>>;

/// The file name of study `id`'s `what`: `study-7-stats.csv`.
fn file_name(id: StudyId, what: &str) -> String {
    format!("study-{id}-{what}")
}

/// `GET /api/studies/ID/stats.csv`.
pub async fn stats_csv(dashboard: &Dashboard, caller: &Caller, id: StudyId) -> Reply {
    let row = match readable(dashboard.store.as_ref(), &dashboard.access, caller, id).await {
        Ok(row) => row,
        Err(status) => return reply::refused(&status),
    };
    let metrics = dashboard.labels.of(&row).metrics.clone();
    let header = format!("{}\n", report::STATS_HEADER);
    let write = move |out: &mut Vec<u8>, window: &rmuq::Window| report::write_stats(out, &metrics, window);
    csv(dashboard.store.clone(), id, header, write, &file_name(id, "stats.csv"))
}

/// `GET /api/studies/ID/schedule.csv`.
pub async fn schedule_csv(dashboard: &Dashboard, caller: &Caller, id: StudyId) -> Reply {
    let row = match readable(dashboard.store.as_ref(), &dashboard.access, caller, id).await {
        Ok(row) => row,
        Err(status) => return reply::refused(&status),
    };
    let first = match dashboard.store.windows(id, 0, 1).await {
        Ok(first) => first,
        Err(e) => return reply::refused(&crate::status::store_failed(e)),
    };
    let sigma = first.first().map(|w| stored::decode(&w.body)).transpose();
    let gravity = match sigma {
        Ok(window) => match window.as_ref().and_then(|w| w.steps.first()).and_then(|s| s.sigma) {
            Some(sigma) => sigma.sigma_g.is_some(),
            None => {
                let message = format!("{} reports no dispersions (no random-matrix series)", record::name(row.id));
                return reply::refused_with(StatusCode::NOT_FOUND, &message);
            }
        },
        Err(status) => return reply::refused(&status),
    };
    let header = format!("{}\n", report::schedule_header(gravity));
    let write = |out: &mut Vec<u8>, window: &rmuq::Window| report::write_schedule(out, window);
    csv(dashboard.store.clone(), id, header, write, &file_name(id, "schedule.csv"))
}

/// Streams `header`, then `write` of every stored window.
fn csv(
    store: std::sync::Arc<dyn Store>,
    id: StudyId,
    header: String,
    write: impl Fn(&mut Vec<u8>, &rmuq::Window) -> std::io::Result<()> + Send + 'static,
    name: &str,
) -> Reply {
    let (chunks, body) = mpsc::channel(4);
    tokio::spawn(async move {
        if send(&chunks, header.into_bytes()).await.is_err() {
            return;
        }
        let mut reader = stored::Reader::new(id, 0);
        loop {
            let batch = match reader.batch(store.as_ref()).await {
                Ok(batch) if batch.is_empty() => return,
                Ok(batch) => batch,
                Err(status) => {
                    tracing::warn!(study = id, error = %status.message(), "dashboard: a download stopped");
                    let _ = chunks.send(Err(status.message().to_owned().into())).await;
                    return;
                }
            };
            // One chunk per window, as the store gives them.
            for window in batch {
                let mut out = Vec::new();
                if write(&mut out, &window).is_err() || send(&chunks, out).await.is_err() {
                    return;
                }
            }
        }
    });
    reply::download("text/csv; charset=utf-8", name, StreamBody::new(ReceiverStream::new(body)).boxed())
}

async fn send(chunks: &Chunks, bytes: Vec<u8>) -> Result<(), ()> {
    chunks.send(Ok(Frame::data(Bytes::from(bytes)))).await.map_err(|_| ())
}

/// `GET /api/studies/ID/summary.json`: the file `rmuq run` writes.
pub async fn summary_json(dashboard: &Dashboard, caller: &Caller, id: StudyId) -> Reply {
    let row = match readable(dashboard.store.as_ref(), &dashboard.access, caller, id).await {
        Ok(row) => row,
        Err(status) => return reply::refused(&status),
    };
    match super::api::summary_of(&row) {
        Some(summary) => {
            let mut text = report::summary_json(&summary);
            text.push('\n');
            reply::download("application/json", &file_name(id, "summary.json"), reply::full(text))
        }
        None => {
            let message = format!("{} has no summary: it has not succeeded", record::name(id));
            reply::refused_with(StatusCode::NOT_FOUND, &message)
        }
    }
}
