//! The gRPC handlers of `rmuq.v1.Studies`: thin on purpose.
//!
//! A handler first learns who is calling ([`crate::identity`]) and charges
//! the caller's rate bucket ([`crate::rate`]), then checks what can be
//! checked without state (names, the study itself through [`rmuq::validate`]),
//! then either reads the store (Get, List) or asks the queue task (Create,
//! Cancel, Delete, Watch's subscription). No handler owns state, so no
//! handler can disagree with another about it.
//!
//! Authorization is stated here once: cancel and delete need the study's
//! owner or an admin; reading needs nothing more than being authenticated,
//! unless the server runs with `visibility = "owner"`, where another
//! owner's study is reported as not found (its existence is not told).

use std::sync::Arc;

use prost::Message;
use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use tokio::sync::{Semaphore, watch as signal};
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Code, Request, Response, Status};
use tracing::info;

use crate::follow;
use crate::identity::{Access, Caller, Identify, changeable, readable};
use crate::limits::Limits;
use crate::rate::RateLimit;
use crate::record::{self, now, record};
use crate::run::queue::QueueHandle;
use crate::status::store_failed;
use crate::store::{ListQuery, NewStudy, Store, StudyId, StudyRow};
use crate::throughput::Throughput;

/// Longest accepted `request_id` and owner filter.
const MAX_ID_LEN: usize = 128;
const DEFAULT_PAGE_SIZE: i32 = 50;
const MAX_PAGE_SIZE: i32 = 1_000;

pub struct StudiesService {
    pub queue: QueueHandle,
    pub store: Arc<dyn Store>,
    pub limits: Limits,
    pub watchers: Arc<Semaphore>,
    pub shutdown: signal::Receiver<bool>,
    /// How this listener knows its callers.
    pub identify: Identify,
    pub access: Arc<Access>,
    /// Shared by every listener, so that an owner has one bucket.
    pub rate: Arc<RateLimit>,
    /// The server's measured rate, for the expected run time of a study just queued.
    pub throughput: Arc<Throughput>,
    /// The dashboard's login links (`None`: no dashboard is served).
    pub links: Option<Arc<crate::dashboard::Links>>,
}

impl StudiesService {
    /// The caller of `request`, charged one request of their rate.
    async fn caller<T>(&self, request: &Request<T>) -> Result<Caller, Status> {
        let caller = self.identify.caller(request).await?;
        self.rate.admit(&caller.owner)?;
        Ok(caller)
    }

    /// The study `id` if `caller` may read it (another owner's study is
    /// "not found" under owner visibility).
    async fn readable(&self, caller: &Caller, id: StudyId) -> Result<StudyRow, Status> {
        readable(self.store.as_ref(), &self.access, caller, id).await
    }

    /// A valid study as the queue stores it.
    fn new_study(
        &self,
        owner: String,
        priority: i32,
        request_id: String,
        study: &rmuq::Study,
        plan: &rmuq::Plan,
    ) -> Result<NewStudy, Status> {
        // Canonical bytes: equal studies compare equal for idempotent creates.
        let spec = v1::Study::from(study).encode_to_vec();
        let most = self.limits.study_bytes();
        if spec.len() > most {
            return Err(error::invalid_request("study", format!("encodes to {} bytes; at most {most}", spec.len())));
        }
        let total_steps = plan.total_steps();
        // A study run until precise is counted at its budget: the most it may compute.
        let samples = plan.precision.as_ref().map_or(plan.samples, |p| p.max_samples);
        let sample_steps = record::work(samples as u64, total_steps);
        Ok(NewStudy { owner, priority, request_id, spec, total_steps, sample_steps, create_time: now() })
    }

    /// The record of a study just queued, with the time its run is expected
    /// to take at the server's measured rate (none before one was measured).
    fn queued(&self, row: &StudyRow) -> v1::StudyRecord {
        let mut queued = record(row);
        queued.estimated_seconds = self.throughput.estimate(queued.sample_steps);
        info!(
            study = row.id,
            sample_steps = queued.sample_steps,
            estimated_seconds = queued.estimated_seconds,
            "the work of a study queued"
        );
        queued
    }

    /// Checks what a create request may ask for whatever its study: the
    /// priority ceiling and the request id's length.
    fn check_create(&self, caller: &Caller, priority: i32, request_id: &str) -> Result<(), Status> {
        let ceiling = self.limits.max_priority;
        if priority > ceiling && !caller.admin {
            return Err(error::status(
                Code::PermissionDenied,
                reason::PRIORITY_RESERVED,
                format!(
                    "priority {priority} is above the ceiling of {ceiling} (max_priority); only an admin may raise it"
                ),
            ));
        }
        if request_id.len() > MAX_ID_LEN {
            return Err(error::invalid_request("request_id", format!("must be at most {MAX_ID_LEN} characters")));
        }
        Ok(())
    }

    /// The study `id` if `caller` may `verb` it (cancel, delete).
    async fn changeable(&self, caller: &Caller, id: StudyId, verb: &str) -> Result<StudyRow, Status> {
        changeable(self.store.as_ref(), &self.access, caller, id, verb).await
    }
}

fn study_id(name: &str) -> Result<StudyId, Status> {
    record::parse_name(name).ok_or_else(|| {
        error::invalid_request("name", format!("must be \"studies/{{id}}\" with a positive id (got {name:?})"))
    })
}

/// An opaque AIP-158 page token: where the last page ended, and the filter it
/// was for (a token is refused with another filter).
/// It also names the caller it was given to, so a token passed to another
/// user is refused rather than read as theirs.
fn page_token(before: StudyId, state: i32, owner: &str, caller: &str) -> String {
    format!("{before}.{state}.{}.{caller}", owner.len())
        .bytes()
        .chain(owner.bytes())
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn parse_page_token(token: &str, state: i32, owner: &str, caller: &str) -> Result<Option<StudyId>, Status> {
    if token.is_empty() {
        return Ok(None);
    }
    let invalid = || {
        error::invalid_request("page_token", "is not a token from a listing with the same filters by the same caller")
    };
    let bytes = (0..token.len())
        .step_by(2)
        .map(|i| token.get(i..i + 2).and_then(|h| u8::from_str_radix(h, 16).ok()))
        .collect::<Option<Vec<u8>>>()
        .ok_or_else(invalid)?;
    let text = String::from_utf8(bytes).map_err(|_| invalid())?;
    let mut parts = text.splitn(4, '.');
    let before: StudyId = parts.next().and_then(|p| p.parse().ok()).ok_or_else(invalid)?;
    let same_state = parts.next() == Some(state.to_string().as_str());
    let owner_len = parts.next().and_then(|p| p.parse::<usize>().ok()).ok_or_else(invalid)?;
    // The owner filter is last, after the caller, by its length: names may hold dots.
    let rest = parts.next().ok_or_else(invalid)?;
    let split = rest.len().checked_sub(owner_len).ok_or_else(invalid)?;
    let (given_to, filter) = (rest.get(..split).ok_or_else(invalid)?, rest.get(split..).ok_or_else(invalid)?);
    if !(same_state && filter == owner && given_to == caller) {
        return Err(invalid());
    }
    Ok(Some(before))
}

/// Room in a listing message for the page token and framing.
const PAGE_ENVELOPE_BYTES: usize = 1_024;

/// The leading records that fit in one message of `max_message_bytes` (at
/// least one, which always fits: a study is at most a quarter of a message).
fn fitting(records: impl Iterator<Item = v1::StudyRecord>, max_message_bytes: usize) -> Vec<v1::StudyRecord> {
    let budget = max_message_bytes.saturating_sub(PAGE_ENVELOPE_BYTES);
    let mut bytes = 0;
    let mut out = Vec::new();
    for r in records {
        let len = r.encoded_len();
        bytes += 1 + prost::length_delimiter_len(len) + len;
        if !out.is_empty() && bytes > budget {
            break;
        }
        out.push(r);
    }
    out
}

#[tonic::async_trait]
impl rmuq_proto::Studies for StudiesService {
    async fn create_study(
        &self,
        request: Request<v1::CreateStudyRequest>,
    ) -> Result<Response<v1::StudyRecord>, Status> {
        let caller = self.caller(&request).await?;
        let owner = caller.owner.clone();
        let request = request.into_inner();
        self.check_create(&caller, request.priority, &request.request_id)?;
        let Some(spec) = request.study else {
            return Err(error::invalid_request("study", "is required (an empty study runs every default)"));
        };
        let study = rmuq::Study::from(spec);
        let plan = rmuq::validate(&study, &self.limits.study()).map_err(|invalid| {
            info!(owner = %owner, fields = invalid.0.len(), "refused an invalid study");
            error::invalid_study(&invalid)
        })?;
        let new = self.new_study(owner, request.priority, request.request_id, &study, &plan)?;
        let row = self.queue.create(new).await?;
        Ok(Response::new(self.queued(&row)))
    }

    async fn create_evaluation(
        &self,
        request: Request<v1::CreateEvaluationRequest>,
    ) -> Result<Response<v1::CreateEvaluationResponse>, Status> {
        let caller = self.caller(&request).await?;
        let owner = caller.owner.clone();
        let request = request.into_inner();
        // Room for the "/designs[k]" suffix of each design's request id.
        let suffix = format!("/designs[{}]", request.designs.len());
        if !request.request_id.is_empty() && request.request_id.len() + suffix.len() > MAX_ID_LEN {
            let most = MAX_ID_LEN - suffix.len();
            return Err(error::invalid_request("request_id", format!("must be at most {most} characters here")));
        }
        self.check_create(&caller, request.priority, &request.request_id)?;
        let most = self.limits.max_queued_per_owner;
        if request.designs.is_empty() || request.designs.len() > most {
            return Err(error::invalid_request(
                "designs",
                format!("must hold 1 to {most} designs (max_queued_per_owner; got {})", request.designs.len()),
            ));
        }
        let Some(spec) = request.study else {
            return Err(error::invalid_request("study", "is required (an empty study runs every default)"));
        };
        let base = rmuq::Study::from(spec);
        let refused = |invalid: rmuq::InvalidStudy| {
            info!(owner = %owner, fields = invalid.0.len(), "refused an invalid evaluation");
            error::invalid_study(&invalid)
        };
        // The core's one override rule; nothing is queued unless every design is valid.
        let designs = rmuq_proto::convert::designs_from_pb(request.designs).map_err(refused)?;
        let plans = rmuq::design::prepare(&base, &designs, &self.limits.study()).map_err(refused)?;
        let mut batch = Vec::with_capacity(designs.len());
        for (k, (design, plan)) in designs.iter().zip(&plans).enumerate() {
            let study = design.apply(&base).expect("prepare applied every design");
            let request_id = if request.request_id.is_empty() {
                String::new()
            } else {
                format!("{}/designs[{k}]", request.request_id)
            };
            batch.push(self.new_study(owner.clone(), request.priority, request_id, &study, plan)?);
        }
        let rows = self.queue.create_batch(batch).await?;
        info!(owner = %owner, designs = rows.len(), "queued an evaluation");
        Ok(Response::new(v1::CreateEvaluationResponse { studies: rows.iter().map(|r| self.queued(r)).collect() }))
    }

    async fn get_study(&self, request: Request<v1::GetStudyRequest>) -> Result<Response<v1::StudyRecord>, Status> {
        let caller = self.caller(&request).await?;
        let id = study_id(&request.get_ref().name)?;
        let row = self.readable(&caller, id).await?;
        Ok(Response::new(record(&row)))
    }

    async fn list_studies(
        &self,
        request: Request<v1::ListStudiesRequest>,
    ) -> Result<Response<v1::ListStudiesResponse>, Status> {
        let caller = self.caller(&request).await?;
        let request = request.into_inner();
        if request.owner.len() > MAX_ID_LEN {
            return Err(error::invalid_request("owner", format!("must be at most {MAX_ID_LEN} characters")));
        }
        let size = match request.page_size {
            n if n < 0 => return Err(error::invalid_request("page_size", format!("must be >= 0 (got {n})"))),
            0 => DEFAULT_PAGE_SIZE,
            n => n.min(MAX_PAGE_SIZE),
        };
        let state = match State::try_from(request.state) {
            Ok(State::Unspecified) => None,
            Ok(state) => Some(state),
            Err(_) => return Err(error::invalid_request("state", format!("unknown state {}", request.state))),
        };
        let before = parse_page_token(&request.page_token, request.state, &request.owner, &caller.owner)?;
        let requested = (!request.owner.is_empty()).then(|| request.owner.clone());
        let Ok(owner) = self.access.listing_owner(&caller, requested) else {
            // Nobody else's studies are visible: an empty page, as for an owner with none.
            return Ok(Response::new(v1::ListStudiesResponse::default()));
        };
        let query = ListQuery { before, limit: size as u32 + 1, state, owner };
        let mut rows = self.store.list(query).await.map_err(store_failed)?;
        let mut more = rows.len() > size as usize;
        rows.truncate(size as usize);
        let studies = fitting(rows.iter().map(record), self.limits.max_message_bytes);
        more |= studies.len() < rows.len();
        let next_page_token = match rows.get(studies.len().wrapping_sub(1)) {
            Some(last) if more => page_token(last.id, request.state, &request.owner, &caller.owner),
            _ => String::new(),
        };
        Ok(Response::new(v1::ListStudiesResponse { studies, next_page_token }))
    }

    async fn cancel_study(
        &self,
        request: Request<v1::CancelStudyRequest>,
    ) -> Result<Response<v1::StudyRecord>, Status> {
        let caller = self.caller(&request).await?;
        let id = study_id(&request.get_ref().name)?;
        self.changeable(&caller, id, "cancel").await?;
        info!(study = id, by = %caller.owner, "cancel requested");
        let row = self.queue.cancel(id).await?;
        Ok(Response::new(record(&row)))
    }

    async fn delete_study(&self, request: Request<v1::DeleteStudyRequest>) -> Result<Response<()>, Status> {
        let caller = self.caller(&request).await?;
        let id = study_id(&request.get_ref().name)?;
        self.changeable(&caller, id, "delete").await?;
        info!(study = id, by = %caller.owner, "delete requested");
        self.queue.delete(id).await?;
        Ok(Response::new(()))
    }

    type WatchStudyStream = ReceiverStream<follow::Item>;

    async fn watch_study(
        &self,
        request: Request<v1::WatchStudyRequest>,
    ) -> Result<Response<Self::WatchStudyStream>, Status> {
        let caller = self.caller(&request).await?;
        let request = request.into_inner();
        let id = study_id(&request.name)?;
        self.readable(&caller, id).await?;
        let permit = follow::permit(&self.watchers, self.limits.max_watchers)?;
        let settings =
            follow::Settings { shutdown: self.shutdown.clone(), max_message_bytes: self.limits.max_message_bytes };
        let stream = follow::open(&self.queue, self.store.clone(), id, request.from_step, settings, permit).await?;
        Ok(Response::new(ReceiverStream::new(stream)))
    }

    async fn create_login_link(
        &self,
        request: Request<v1::CreateLoginLinkRequest>,
    ) -> Result<Response<v1::LoginLink>, Status> {
        let caller = self.caller(&request).await?;
        let Some(links) = &self.links else {
            return Err(error::status(
                Code::FailedPrecondition,
                reason::NO_DASHBOARD,
                "this server serves no dashboard: its operator starts it with --http ADDR (docs/server.md)",
            ));
        };
        let who = crate::dashboard::session::Who { caller, proof: self.identify.proof(&request) };
        info!(owner = %who.caller.owner, "login link issued");
        Ok(Response::new(links.issue(who)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_tokens_round_trip_only_with_the_same_filter() {
        let token = page_token(17, 2, "ann.b", "cy.d");
        assert_eq!(parse_page_token(&token, 2, "ann.b", "cy.d").unwrap(), Some(17));
        assert!(parse_page_token(&token, 3, "ann.b", "cy.d").is_err());
        assert!(parse_page_token(&token, 2, "bob", "cy.d").is_err());
        assert!(parse_page_token(&token, 2, "b", "cy.d").is_err());
        assert!(parse_page_token(&token, 2, "ann.b", "cy").is_err(), "bound to the caller");
        assert!(parse_page_token(&token, 2, "ann.b", "mallory").is_err());
        assert!(parse_page_token("zz", 2, "ann.b", "cy.d").is_err());
        assert!(parse_page_token("abc", 2, "ann.b", "cy.d").is_err());
        assert_eq!(parse_page_token("", 0, "", "cy.d").unwrap(), None);
        let everyone = page_token(3, 0, "", "cy");
        assert_eq!(parse_page_token(&everyone, 0, "", "cy").unwrap(), Some(3));
        assert!(parse_page_token(&everyone, 0, "", "c").is_err());
    }
}
