//! A study's stored windows, read in batches and decoded into the core's
//! types: what the charts, the downloads and a reload all start from.

use prost::Message;
use rmuq_proto::v1;
use tonic::Status;

use crate::status::store_failed;
use crate::store::{Store, StudyId};

/// Stored windows read per query.
const BATCH: u32 = 64;

/// Reads a study's stored windows batch by batch, in step order.
pub struct Reader {
    id: StudyId,
    next: u64,
}

impl Reader {
    pub fn new(id: StudyId, from_step: u64) -> Reader {
        Reader { id, next: from_step }
    }

    /// The next batch of windows; empty once every stored window was read.
    pub async fn batch(&mut self, store: &dyn Store) -> Result<Vec<rmuq::Window>, Status> {
        let stored = store.windows(self.id, self.next, BATCH).await.map_err(store_failed)?;
        let mut windows = Vec::with_capacity(stored.len());
        for s in stored {
            self.next = self.next.max(s.end_step);
            windows.push(decode(&s.body)?);
        }
        Ok(windows)
    }
}

/// Calls `each` with every stored window of study `id` from `from_step` on, in step order.
pub async fn each_window(
    store: &dyn Store,
    id: StudyId,
    from_step: u64,
    mut each: impl FnMut(rmuq::Window),
) -> Result<(), Status> {
    let mut reader = Reader::new(id, from_step);
    loop {
        let batch = reader.batch(store).await?;
        if batch.is_empty() {
            return Ok(());
        }
        batch.into_iter().for_each(&mut each);
    }
}

/// A stored window, as the core's type.
pub fn decode(body: &[u8]) -> Result<rmuq::Window, Status> {
    let pb = v1::Window::decode(body).map_err(|e| Status::internal(format!("a stored window does not decode: {e}")))?;
    from_pb(pb)
}

pub fn from_pb(pb: v1::Window) -> Result<rmuq::Window, Status> {
    rmuq::Window::try_from(pb).map_err(|e| Status::internal(format!("a stored window is damaged: {e}")))
}
