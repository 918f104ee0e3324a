//! The refusals the server sends, each with its AIP-193 reason, so that a
//! code and a reason always travel together.

use rmuq_proto::error::{self, reason};
use tonic::{Code, Status};

use crate::record;
use crate::store::{StoreError, StudyId};

pub fn not_found(id: StudyId) -> Status {
    error::status(Code::NotFound, reason::STUDY_NOT_FOUND, format!("no study {}", record::name(id)))
}

pub fn shutting_down() -> Status {
    error::status(Code::Unavailable, reason::SHUTTING_DOWN, "the server is shutting down; retry after it restarts")
}

/// A database failure: logged, and answered UNAVAILABLE because it is
/// usually temporary (a full disk, a busy database) and nothing was changed:
/// the same request is safe to send again.
pub fn store_failed(e: StoreError) -> Status {
    tracing::error!(error = %e, "store failed");
    store_unavailable(e)
}

/// The answer to a request that a failing store could not serve.
pub fn store_unavailable(cause: impl std::fmt::Display) -> Status {
    error::status(Code::Unavailable, reason::STORE_FAILED, format!("the study store failed: {cause}; retry later"))
}
