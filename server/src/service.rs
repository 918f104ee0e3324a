//! The gRPC handlers of `rmuq.v1.Studies`: thin on purpose.
//!
//! A handler reads the request, checks what can be checked without state
//! (the owner header, names, the study itself through [`rmuq::validate`]),
//! then either reads the store (Get, List) or asks the queue task (Create,
//! Cancel, Delete, Watch's subscription). No handler owns state, so no
//! handler can disagree with another about it.

use std::sync::Arc;

use prost::Message;
use rmuq_proto::error::{self, reason};
use rmuq_proto::v1::{self, State};
use rmuq_proto::{DEFAULT_OWNER, OWNER_HEADER};
use tokio::sync::{Semaphore, watch as signal};
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Code, Request, Response, Status};
use tracing::info;

use crate::limits::Limits;
use crate::queue::QueueHandle;
use crate::record::{self, now, record};
use crate::status::{not_found, store_failed};
use crate::store::{ListQuery, NewStudy, Store, StudyId};
use crate::watch::{self, Watcher};

/// Longest accepted `request_id` and owner name.
const MAX_ID_LEN: usize = 128;
const DEFAULT_PAGE_SIZE: i32 = 50;
const MAX_PAGE_SIZE: i32 = 1_000;

pub struct StudiesService {
    pub queue: QueueHandle,
    pub store: Arc<dyn Store>,
    pub limits: Limits,
    pub watchers: Arc<Semaphore>,
    pub shutdown: signal::Receiver<bool>,
}

/// The owner of a request: its `x-rmuq-owner` header, or `anonymous`.
fn owner<T>(request: &Request<T>) -> Result<String, Status> {
    let Some(value) = request.metadata().get(OWNER_HEADER) else { return Ok(DEFAULT_OWNER.into()) };
    let owner = value.to_str().map_err(|_| error::invalid_request(OWNER_HEADER, "must be printable ASCII"))?.trim();
    if owner.len() > MAX_ID_LEN {
        return Err(error::invalid_request(OWNER_HEADER, format!("must be at most {MAX_ID_LEN} characters")));
    }
    Ok(if owner.is_empty() { DEFAULT_OWNER.into() } else { owner.into() })
}

fn study_id(name: &str) -> Result<StudyId, Status> {
    record::parse_name(name).ok_or_else(|| {
        error::invalid_request("name", format!("must be \"studies/{{id}}\" with a positive id (got {name:?})"))
    })
}

/// An opaque AIP-158 page token: where the last page ended, and the filter it
/// was for (a token is refused with another filter).
fn page_token(before: StudyId, state: i32, owner: &str) -> String {
    format!("{before}.{state}.{owner}").bytes().map(|b| format!("{b:02x}")).collect()
}

fn parse_page_token(token: &str, state: i32, owner: &str) -> Result<Option<StudyId>, Status> {
    if token.is_empty() {
        return Ok(None);
    }
    let invalid = || error::invalid_request("page_token", "is not a token from a listing with the same filters");
    let bytes = (0..token.len())
        .step_by(2)
        .map(|i| token.get(i..i + 2).and_then(|h| u8::from_str_radix(h, 16).ok()))
        .collect::<Option<Vec<u8>>>()
        .ok_or_else(invalid)?;
    let text = String::from_utf8(bytes).map_err(|_| invalid())?;
    let mut parts = text.splitn(3, '.');
    let before: StudyId = parts.next().and_then(|p| p.parse().ok()).ok_or_else(invalid)?;
    let same_filter = parts.next() == Some(state.to_string().as_str()) && parts.next() == Some(owner);
    if !same_filter {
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
        let owner = owner(&request)?;
        let request = request.into_inner();
        if request.request_id.len() > MAX_ID_LEN {
            return Err(error::invalid_request("request_id", format!("must be at most {MAX_ID_LEN} characters")));
        }
        let Some(spec) = request.study else {
            return Err(error::invalid_request("study", "is required (an empty study runs every default)"));
        };
        let study = rmuq::Study::from(spec);
        let plan = rmuq::validate(&study, &self.limits.study()).map_err(|invalid| {
            info!(owner = %owner, fields = invalid.0.len(), "refused an invalid study");
            error::invalid_study(&invalid)
        })?;
        // Canonical bytes: equal studies compare equal for idempotent creates.
        let spec = v1::Study::from(&study).encode_to_vec();
        let most = self.limits.study_bytes();
        if spec.len() > most {
            return Err(error::invalid_request("study", format!("encodes to {} bytes; at most {most}", spec.len())));
        }
        let new = NewStudy {
            owner,
            priority: request.priority,
            request_id: request.request_id,
            spec,
            total_steps: plan.task.steps as u64 + 1,
            create_time: now(),
        };
        let row = self.queue.create(new).await?;
        Ok(Response::new(record(&row)))
    }

    async fn get_study(&self, request: Request<v1::GetStudyRequest>) -> Result<Response<v1::StudyRecord>, Status> {
        let id = study_id(&request.get_ref().name)?;
        let row = self.store.get(id).await.map_err(store_failed)?.ok_or_else(|| not_found(id))?;
        Ok(Response::new(record(&row)))
    }

    async fn list_studies(
        &self,
        request: Request<v1::ListStudiesRequest>,
    ) -> Result<Response<v1::ListStudiesResponse>, Status> {
        let request = request.into_inner();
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
        let before = parse_page_token(&request.page_token, request.state, &request.owner)?;
        let query = ListQuery {
            before,
            limit: size as u32 + 1,
            state,
            owner: (!request.owner.is_empty()).then(|| request.owner.clone()),
        };
        let mut rows = self.store.list(query).await.map_err(store_failed)?;
        let mut more = rows.len() > size as usize;
        rows.truncate(size as usize);
        let studies = fitting(rows.iter().map(record), self.limits.max_message_bytes);
        more |= studies.len() < rows.len();
        let next_page_token = match rows.get(studies.len().wrapping_sub(1)) {
            Some(last) if more => page_token(last.id, request.state, &request.owner),
            _ => String::new(),
        };
        Ok(Response::new(v1::ListStudiesResponse { studies, next_page_token }))
    }

    async fn cancel_study(
        &self,
        request: Request<v1::CancelStudyRequest>,
    ) -> Result<Response<v1::StudyRecord>, Status> {
        let by = owner(&request)?;
        let id = study_id(&request.get_ref().name)?;
        info!(study = id, by = %by, "cancel requested");
        let row = self.queue.cancel(id).await?;
        Ok(Response::new(record(&row)))
    }

    async fn delete_study(&self, request: Request<v1::DeleteStudyRequest>) -> Result<Response<()>, Status> {
        let id = study_id(&request.get_ref().name)?;
        self.queue.delete(id).await?;
        Ok(Response::new(()))
    }

    type WatchStudyStream = ReceiverStream<watch::Item>;

    async fn watch_study(
        &self,
        request: Request<v1::WatchStudyRequest>,
    ) -> Result<Response<Self::WatchStudyStream>, Status> {
        let request = request.into_inner();
        let id = study_id(&request.name)?;
        let permit = self.watchers.clone().try_acquire_owned().map_err(|_| {
            error::status(
                Code::ResourceExhausted,
                reason::TOO_MANY_WATCHERS,
                format!(
                    "the server already serves {} watch streams (the limit); retry later",
                    self.limits.max_watchers
                ),
            )
        })?;
        // Subscribe first: whatever is broadcast after this is received, and
        // whatever was broadcast before is already in the store read next.
        let live = self.queue.subscribe(id).await?;
        let row = self.store.get(id).await.map_err(store_failed)?.ok_or_else(|| not_found(id))?;
        let watcher = Watcher {
            id,
            from_step: request.from_step,
            store: self.store.clone(),
            shutdown: self.shutdown.clone(),
            permit,
            max_message_bytes: self.limits.max_message_bytes,
        };
        Ok(Response::new(ReceiverStream::new(watch::spawn(watcher, live, row))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_tokens_round_trip_only_with_the_same_filter() {
        let token = page_token(17, 2, "ann.b");
        assert_eq!(parse_page_token(&token, 2, "ann.b").unwrap(), Some(17));
        assert!(parse_page_token(&token, 3, "ann.b").is_err());
        assert!(parse_page_token(&token, 2, "bob").is_err());
        assert!(parse_page_token("zz", 2, "ann.b").is_err());
        assert!(parse_page_token("abc", 2, "ann.b").is_err());
        assert_eq!(parse_page_token("", 0, "").unwrap(), None);
    }
}
