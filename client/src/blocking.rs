//! A blocking wrapper of [`crate::client::Client`] for plain loops.
//!
//! A design-optimisation loop wants `let result = client.run(&study)?;` and
//! nothing else. Each blocking client owns a small tokio runtime and drives
//! the async client on it; a watch becomes an iterator.

use rmuq::Study;

use crate::client::{self, CreateOptions, Event, ListFilter, Options, StudyResult};
use crate::error::{Error, Result};
use crate::record::StudyInfo;

pub struct Client {
    runtime: tokio::runtime::Runtime,
    inner: client::Client,
}

impl Client {
    pub fn connect(address: &str, options: Options) -> Result<Client> {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| Error::Failure(format!("cannot start the client runtime: {e}")))?;
        let inner = runtime.block_on(client::Client::connect(address, options))?;
        Ok(Client { runtime, inner })
    }

    pub fn create(&self, study: &Study, options: &CreateOptions) -> Result<StudyInfo> {
        self.runtime.block_on(self.inner.create(study, options))
    }

    pub fn get(&self, id: &str) -> Result<StudyInfo> {
        self.runtime.block_on(self.inner.get(id))
    }

    pub fn list(&self, filter: &ListFilter) -> Result<Vec<StudyInfo>> {
        self.runtime.block_on(self.inner.list(filter))
    }

    pub fn cancel(&self, id: &str) -> Result<StudyInfo> {
        self.runtime.block_on(self.inner.cancel(id))
    }

    pub fn delete(&self, id: &str) -> Result<()> {
        self.runtime.block_on(self.inner.delete(id))
    }

    /// Events of a study from `from_step` on, reconnecting as needed.
    pub fn watch(&self, id: &str, from_step: u64) -> Watch<'_> {
        Watch { runtime: &self.runtime, inner: self.inner.watch(id, from_step) }
    }

    /// Creates `study` and waits for its result.
    pub fn run(&self, study: &Study) -> Result<StudyResult> {
        self.runtime.block_on(self.inner.run(study))
    }
}

/// A watch as an iterator; it ends after the summary or the error.
pub struct Watch<'c> {
    runtime: &'c tokio::runtime::Runtime,
    inner: client::Watch,
}

impl Iterator for Watch<'_> {
    type Item = Result<Event>;

    fn next(&mut self) -> Option<Result<Event>> {
        self.runtime.block_on(self.inner.next())
    }
}
