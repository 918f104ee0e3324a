//! The dashboard's JSON: who is signed in, the queue, one study, its
//! statistic columns, and cancel and delete. Each handler is a thin layer
//! over the rules every front end shares: readability and the owner rule
//! ([`crate::identity::readable`], [`crate::identity::changeable`]), the
//! listing's owner filter ([`crate::identity::Access::listing_owner`]), and
//! the queue task for every change.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use prost::Message;
use rmuq::Mechanism;
use rmuq::mechanism::labels;
use rmuq_proto::v1::{self, State};
use serde::Serialize;
use serde_json::Value;
use tonic::Status;

use super::columns::{self, Columns};
use super::reply::{self, Reply};
use super::session::Who;
use super::{Dashboard, stored};
use crate::identity::{Caller, Proof, Visibility};
use crate::identity::{changeable, readable};
use crate::record::now;
use crate::status::store_failed;
use crate::store::{ListQuery, StudyId, StudyRow};
use hyper::StatusCode;

/// Studies one queue page lists at most.
pub const MAX_LISTED: u32 = 1_000;
const DEFAULT_LISTED: u32 = 200;
/// Labels kept before the cache starts over.
const MAX_LABELS: usize = 10_000;

/// What a study's spec says, once validated: it never changes, so it is
/// worked out once per study (a URDF robot is parsed to know its metrics).
#[derive(Clone, Debug, Serialize)]
pub struct Label {
    pub name: String,
    pub mechanism: String,
    pub model: String,
    pub samples: u64,
    /// The metrics the study reports, in the order of its windows.
    pub metrics: Vec<String>,
    /// Each metric's axis label with its unit (`dev_x [m]`), in that
    /// order: the labels the command line's figures use.
    pub axes: Vec<String>,
    /// The metric a page opens on: the first that shows the spread of the
    /// uncertain series, as the command line's `uncertainty` figure chooses.
    pub default_metric: Option<String>,
}

/// Labels by study (its id and creation time: a study that replaced a
/// deleted one under the same id in a database restored by hand is
/// another study).
#[derive(Default)]
pub struct Labels(Mutex<HashMap<(StudyId, i64), Arc<Label>>>);

impl Labels {
    pub fn of(&self, row: &StudyRow) -> Arc<Label> {
        let key = (row.id, row.create_time);
        if let Some(label) = self.0.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
            return label.clone();
        }
        let label = Arc::new(label_of(row));
        let mut map = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if map.len() >= MAX_LABELS {
            map.clear();
        }
        map.insert(key, label.clone());
        label
    }
}

/// A stored spec's label; a spec that no longer validates shows its name only.
fn label_of(row: &StudyRow) -> Label {
    let study = v1::Study::decode(row.spec.as_slice()).ok().map(rmuq::Study::from);
    let name = study.as_ref().and_then(|s| s.name.clone()).unwrap_or_default();
    match study.as_ref().map(|s| rmuq::validate(s, &rmuq::Limits::UNLIMITED)) {
        Some(Ok(plan)) => {
            let (mechanism, coordinates) = (plan.mechanism.name(), plan.mechanism.coordinates());
            let axes = plan.metrics.iter().map(|m| labels::axis(m, mechanism, &coordinates)).collect();
            let default_metric =
                labels::spread(&plan.metrics).into_iter().next().or_else(|| plan.metrics.first().cloned());
            Label {
                name,
                mechanism: mechanism.to_owned(),
                model: plan.model.name().to_owned(),
                samples: plan.samples as u64,
                metrics: plan.metrics,
                axes,
                default_metric,
            }
        }
        _ => Label {
            name,
            mechanism: "?".into(),
            model: "?".into(),
            samples: 0,
            metrics: Vec::new(),
            axes: Vec::new(),
            default_metric: None,
        },
    }
}

/// A state as the pages name it: `queued`, `running`, ...
pub fn state_name(state: State) -> String {
    state.as_str_name().to_ascii_lowercase()
}

fn seconds(nanos: i64) -> f64 {
    nanos as f64 * 1e-9
}

/// One line of the queue.
#[derive(Serialize)]
pub struct Line {
    pub id: StudyId,
    pub name: String,
    pub owner: String,
    pub state: String,
    pub mechanism: String,
    pub model: String,
    pub samples: u64,
    pub priority: i32,
    pub steps_done: u64,
    pub total_steps: u64,
    /// Unix seconds.
    pub created: f64,
    pub started: Option<f64>,
    pub ended: Option<f64>,
    /// Steps a second of the current run, measured since it started.
    pub steps_per_second: Option<f64>,
    /// Seconds until it ends at that rate.
    pub eta_seconds: Option<f64>,
    /// Whether the caller may cancel or delete it.
    pub may_change: bool,
}

pub fn line(dashboard: &Dashboard, caller: &Caller, row: &StudyRow) -> Line {
    let label = dashboard.labels.of(row);
    let rate = match (row.state, row.start_time) {
        (State::Running, Some(start)) if row.steps_done > 0 => {
            let elapsed = seconds(now() - start);
            (elapsed > 0.0).then(|| row.steps_done as f64 / elapsed)
        }
        _ => None,
    };
    Line {
        id: row.id,
        name: label.name.clone(),
        owner: row.owner.clone(),
        state: state_name(row.state),
        mechanism: label.mechanism.clone(),
        model: label.model.clone(),
        samples: label.samples,
        priority: row.priority,
        steps_done: row.steps_done,
        total_steps: row.total_steps,
        created: seconds(row.create_time),
        started: row.start_time.map(seconds),
        ended: row.end_time.map(seconds),
        steps_per_second: rate,
        eta_seconds: rate.map(|r| row.total_steps.saturating_sub(row.steps_done) as f64 / r),
        may_change: caller.may_change(&row.owner),
    }
}

#[derive(Serialize)]
struct Me<'a> {
    owner: &'a str,
    admin: bool,
    /// `all` or `owner`: whose studies this caller sees.
    visibility: &'static str,
    signed_in_with: &'static str,
}

pub fn me(dashboard: &Dashboard, who: &Who) -> Reply {
    let visibility = match dashboard.access.visibility {
        Visibility::All => "all",
        Visibility::Owner => "owner",
    };
    let signed_in_with = match who.proof {
        Proof::Peer => "socket",
        Proof::Token(_) => "token",
    };
    reply::json(StatusCode::OK, &Me { owner: &who.caller.owner, admin: who.caller.admin, visibility, signed_in_with })
}

#[derive(Serialize)]
struct Listing {
    studies: Vec<Line>,
    /// Whether more studies passed the filter than were listed.
    more: bool,
}

fn state_filter(text: &str) -> Result<Option<State>, Status> {
    if text.is_empty() {
        return Ok(None);
    }
    match State::from_str_name(&text.to_ascii_uppercase()) {
        Some(State::Unspecified) | None => Err(rmuq_proto::error::invalid_request(
            "state",
            format!("must be one of queued, running, succeeded, failed, cancelled (got {text:?})"),
        )),
        Some(state) => Ok(Some(state)),
    }
}

/// `GET /api/studies?owner=&state=&limit=`: newest first.
pub async fn list(dashboard: &Dashboard, caller: &Caller, query: &HashMap<String, String>) -> Reply {
    let state = match state_filter(query.get("state").map_or("", String::as_str)) {
        Ok(state) => state,
        Err(status) => return reply::refused(&status),
    };
    let limit = match query.get("limit").map(|l| l.parse::<u32>()) {
        None => DEFAULT_LISTED,
        Some(Ok(n)) if (1..=MAX_LISTED).contains(&n) => n,
        Some(_) => return reply::refused_with(StatusCode::BAD_REQUEST, &format!("limit must be in 1..={MAX_LISTED}")),
    };
    let requested = query.get("owner").filter(|o| !o.is_empty()).cloned();
    let Ok(owner) = dashboard.access.listing_owner(caller, requested) else {
        return reply::json(StatusCode::OK, &Listing { studies: Vec::new(), more: false });
    };
    let rows = match dashboard.store.list(ListQuery { before: None, limit: limit + 1, state, owner }).await {
        Ok(rows) => rows,
        Err(e) => return reply::refused(&store_failed(e)),
    };
    let more = rows.len() > limit as usize;
    let studies = rows.iter().take(limit as usize).map(|row| line(dashboard, caller, row)).collect();
    reply::json(StatusCode::OK, &Listing { studies, more })
}

#[derive(Serialize)]
struct Detail {
    #[serde(flatten)]
    line: Line,
    metrics: Vec<String>,
    /// Each metric's axis label, in the order of `metrics`.
    axes: Vec<String>,
    default_metric: Option<String>,
    attempts: u32,
    /// The study as submitted (a URDF document shown by its size only).
    study: Value,
    /// `summary.json` once it succeeded.
    summary: Option<Value>,
    /// Why it failed or was cancelled.
    error: Option<String>,
}

/// The study as a page shows it: its URDF text would be most of it.
fn shown_study(row: &StudyRow) -> Value {
    let Ok(spec) = v1::Study::decode(row.spec.as_slice()) else { return Value::Null };
    let mut study = serde_json::to_value(rmuq::Study::from(spec)).unwrap_or(Value::Null);
    if let Some(text) = study.pointer_mut("/mechanism/urdf_text") {
        let bytes = text.as_str().map_or(0, str::len);
        *text = Value::String(format!("({bytes} bytes of URDF)"));
    }
    study
}

pub fn summary_of(row: &StudyRow) -> Option<rmuq::RunSummary> {
    let pb = v1::Summary::decode(row.summary.as_deref()?).ok()?;
    rmuq::RunSummary::try_from(pb).ok()
}

/// `GET /api/studies/ID`.
pub async fn detail(dashboard: &Dashboard, caller: &Caller, id: StudyId) -> Reply {
    let row = match readable(dashboard.store.as_ref(), &dashboard.access, caller, id).await {
        Ok(row) => row,
        Err(status) => return reply::refused(&status),
    };
    let error = row.error.as_deref().and_then(|e| tonic_types::pb::Status::decode(e).ok()).map(|s| s.message);
    let label = dashboard.labels.of(&row);
    let detail = Detail {
        line: line(dashboard, caller, &row),
        metrics: label.metrics.clone(),
        axes: label.axes.clone(),
        default_metric: label.default_metric.clone(),
        attempts: row.attempts,
        study: shown_study(&row),
        summary: summary_of(&row).and_then(|s| serde_json::to_value(s).ok()),
        error,
    };
    reply::json(StatusCode::OK, &detail)
}

/// The index of the metric a page asked for (the first one by default),
/// or a refusal naming the study's metrics.
pub fn metric_index(label: &Label, asked: Option<&String>) -> Result<usize, Reply> {
    let Some(asked) = asked.filter(|m| !m.is_empty()) else {
        return if label.metrics.is_empty() {
            Err(reply::refused_with(StatusCode::CONFLICT, "this study no longer validates: it has no metrics to show"))
        } else {
            Ok(0)
        };
    };
    label.metrics.iter().position(|m| m == asked).ok_or_else(|| {
        let allowed = label.metrics.join(", ");
        reply::refused_with(StatusCode::BAD_REQUEST, &format!("metric must be one of {allowed} (got {asked:?})"))
    })
}

#[derive(Serialize)]
struct Stats {
    state: String,
    total_steps: u64,
    metrics: Vec<String>,
    #[serde(flatten)]
    columns: Columns,
}

/// `GET /api/studies/ID/stats?metric=NAME&points=N`: every stored step of
/// one metric, folded to about `points` points.
pub async fn stats(dashboard: &Dashboard, caller: &Caller, id: StudyId, query: &HashMap<String, String>) -> Reply {
    let row = match readable(dashboard.store.as_ref(), &dashboard.access, caller, id).await {
        Ok(row) => row,
        Err(status) => return reply::refused(&status),
    };
    let label = dashboard.labels.of(&row);
    let index = match metric_index(&label, query.get("metric")) {
        Ok(index) => index,
        Err(refused) => return refused,
    };
    let points = match query.get("points").map(|p| p.parse::<u64>()) {
        None => columns::DEFAULT_POINTS,
        Some(Ok(p)) if columns::POINTS.contains(&p) => p,
        Some(_) => {
            let (lo, hi) = (columns::POINTS.start(), columns::POINTS.end());
            return reply::refused_with(StatusCode::BAD_REQUEST, &format!("points must be in {lo}..={hi}"));
        }
    };
    let mut columns = Columns::new(&label.metrics[index], index, columns::every_for(row.total_steps, points));
    let read = stored::each_window(dashboard.store.as_ref(), id, 0, |window| {
        window.steps.iter().for_each(|s| columns.push(s));
    })
    .await;
    if let Err(status) = read {
        return reply::refused(&status);
    }
    let stats =
        Stats { state: state_name(row.state), total_steps: row.total_steps, metrics: label.metrics.clone(), columns };
    reply::json(StatusCode::OK, &stats)
}

/// `POST /api/studies/ID/cancel`.
pub async fn cancel(dashboard: &Dashboard, caller: &Caller, id: StudyId) -> Reply {
    if let Err(status) = changeable(dashboard.store.as_ref(), &dashboard.access, caller, id, "cancel").await {
        return reply::refused(&status);
    }
    tracing::info!(study = id, by = %caller.owner, "dashboard: cancel requested");
    match dashboard.queue.cancel(id).await {
        Ok(row) => reply::json(StatusCode::OK, &line(dashboard, caller, &row)),
        Err(status) => reply::refused(&status),
    }
}

/// `POST /api/studies/ID/delete`.
pub async fn delete(dashboard: &Dashboard, caller: &Caller, id: StudyId) -> Reply {
    if let Err(status) = changeable(dashboard.store.as_ref(), &dashboard.access, caller, id, "delete").await {
        return reply::refused(&status);
    }
    tracing::info!(study = id, by = %caller.owner, "dashboard: delete requested");
    match dashboard.queue.delete(id).await {
        Ok(()) => reply::json(StatusCode::OK, &serde_json::json!({ "deleted": id })),
        Err(status) => reply::refused(&status),
    }
}
