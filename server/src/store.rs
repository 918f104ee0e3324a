//! The store: where studies, their specs and every window of statistics live.
//!
//! The server's promise is that nothing a client was told is lost: a study is
//! acknowledged only once it is stored, and a window is streamed only once it
//! is stored. Everything else (the queue order, the live broadcast) can be
//! rebuilt from here after a crash. The trait is deliberately small and
//! speaks in encoded protobuf blobs, so that the PostgreSQL backend
//! ([`postgres`]) is one more file beside [`sqlite`]; it is object-safe (boxed futures) so the server
//! holds an `Arc<dyn Store>` without making every type generic.

#[macro_use]
mod statements;
pub mod claims;
pub mod parts;
pub mod postgres;
pub mod sqlite;

use std::future::Future;
use std::path::Path;
use std::pin::Pin;
use std::sync::Arc;

use rmuq_proto::v1::State;

/// The numeric part of a study's name (`studies/{id}`).
pub type StudyId = i64;

/// Time as nanoseconds since the Unix epoch.
pub type Nanos = i64;

/// A study as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyRow {
    pub id: StudyId,
    pub owner: String,
    pub state: State,
    pub priority: i32,
    pub request_id: String,
    /// The `rmuq.v1.Study` as submitted, canonically encoded.
    pub spec: Vec<u8>,
    pub create_time: Nanos,
    pub start_time: Option<Nanos>,
    pub end_time: Option<Nanos>,
    /// One past the last stored step.
    pub steps_done: u64,
    pub total_steps: u64,
    pub attempts: u32,
    /// Encoded `google.rpc.Status` (FAILED, CANCELLED).
    pub error: Option<Vec<u8>>,
    /// Encoded `rmuq.v1.Summary` (SUCCEEDED).
    pub summary: Option<Vec<u8>>,
}

impl StudyRow {
    pub fn is_final(&self) -> bool {
        is_final(self.state)
    }
}

/// Whether a study in `state` will never change again.
pub fn is_final(state: State) -> bool {
    matches!(state, State::Succeeded | State::Failed | State::Cancelled)
}

/// What a new study is stored with.
#[derive(Clone, Debug)]
pub struct NewStudy {
    pub owner: String,
    pub priority: i32,
    pub request_id: String,
    pub spec: Vec<u8>,
    pub total_steps: u64,
    /// Samples × reported steps: what the per-owner work limit counts (a
    /// shared store keeps it, so that the limit holds across servers).
    pub sample_steps: u64,
    pub create_time: Nanos,
}

/// Whose write a change of a study is. A run holds its study as attempt
/// `n` (the row's `attempts` once started or claimed); every write it makes
/// names that attempt, so once another server has taken the study over (the
/// attempt moved on) the old run's late writes change nothing and fail with
/// [`StoreError::Fenced`]. With one server per database no write is ever
/// stale, and the same rule costs one comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fence {
    /// The run of attempt `n`, while the study is unfinished.
    Attempt(u32),
    /// Nobody: only a QUEUED study is changed (a cancel before it starts).
    Queued,
}

impl Fence {
    /// The fence as one SQL parameter: the attempt, or -1 for [`Fence::Queued`]
    /// (see [`fence_condition`]).
    pub(crate) fn code(self) -> i64 {
        match self {
            Fence::Attempt(n) => i64::from(n),
            Fence::Queued => -1,
        }
    }
}

/// `(state, count)` rows as the trait gives them.
pub(crate) fn counts_of(
    rows: impl Iterator<Item = Result<(i32, i64), sqlx::Error>>,
) -> Result<Vec<(State, u64)>, StoreError> {
    rows.map(|row| {
        let (state, n) = row?;
        Ok((State::try_from(state).map_err(|_| StoreError::BadState(state))?, n as u64))
    })
    .collect()
}

/// A fenced write's result: no row changed means the fence held it off.
pub(crate) fn fenced(id: StudyId, rows_changed: u64) -> Result<(), StoreError> {
    if rows_changed == 0 { Err(StoreError::Fenced(id)) } else { Ok(()) }
}

/// The SQL condition a fenced write adds, with `code` the placeholder that
/// binds [`Fence::code`]; the same text in both backends' dialects.
pub(crate) fn fence_condition(code: &str) -> String {
    let (queued, running) = (State::Queued as i32, State::Running as i32);
    format!(
        "(({code} >= 0 AND attempts = {code} AND state IN ({queued}, {running})) OR ({code} < 0 AND state = {queued}))"
    )
}

/// One engine window of statistics: steps `first_step .. end_step`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StoredWindow {
    pub first_step: u64,
    pub end_step: u64,
    /// The `rmuq.v1.Window`, encoded.
    pub body: Vec<u8>,
}

/// A page of a listing, newest first.
#[derive(Clone, Debug, Default)]
pub struct ListQuery {
    /// Only studies with a smaller id (the previous page's last).
    pub before: Option<StudyId>,
    pub limit: u32,
    pub state: Option<State>,
    pub owner: Option<String>,
}

/// How a study ended.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// With the encoded `rmuq.v1.Summary`.
    Succeeded(Vec<u8>),
    /// With the encoded `google.rpc.Status`.
    Failed(Vec<u8>),
    /// With the encoded `google.rpc.Status`.
    Cancelled(Vec<u8>),
}

impl Outcome {
    pub fn state(&self) -> State {
        match self {
            Outcome::Succeeded(_) => State::Succeeded,
            Outcome::Failed(_) => State::Failed,
            Outcome::Cancelled(_) => State::Cancelled,
        }
    }
}

/// A bearer token as stored: never the token, only its SHA-256.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TokenRow {
    /// Shown by `token list`, named by `token revoke`.
    pub id: i64,
    /// The owner every request with this token acts as.
    pub owner: String,
    /// Whether the holder may cancel and delete every owner's studies.
    pub admin: bool,
    pub create_time: Nanos,
    /// Set once revoked: the token is refused from then on.
    pub revoke_time: Option<Nanos>,
}

/// What a new token is stored with.
#[derive(Clone, Debug)]
pub struct NewToken {
    /// SHA-256 of the token's text.
    pub hash: [u8; 32],
    pub owner: String,
    pub admin: bool,
    pub create_time: Nanos,
}

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database: {0}")]
    Db(#[from] sqlx::Error),
    #[error("database schema: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    #[error("database holds an unknown state {0}")]
    BadState(i32),
    #[error("study {0} is not in the database")]
    Missing(StudyId),
    #[error("study {0} is no longer this run's: it was taken over by another run, or it ended")]
    Fenced(StudyId),
    #[error(
        "{} is in use by another rmuq server (it holds the lock {}); stop that server or choose another database",
        db.display(),
        lock.display()
    )]
    Locked { db: std::path::PathBuf, lock: std::path::PathBuf },
}

/// Where the studies live, from the `db` setting: a `postgres://` (or
/// `postgresql://`) URL names a PostgreSQL database; anything else is a
/// SQLite file, with or without a `sqlite://` prefix.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    Sqlite(std::path::PathBuf),
    Postgres(String),
}

impl Location {
    pub fn of(db: &Path) -> Location {
        let text = db.to_string_lossy();
        if text.starts_with("postgres://") || text.starts_with("postgresql://") {
            Location::Postgres(text.into_owned())
        } else if let Some(path) = text.strip_prefix("sqlite://") {
            Location::Sqlite(path.into())
        } else {
            Location::Sqlite(db.to_owned())
        }
    }

    /// The store a server runs on: a SQLite file is locked against a second
    /// server; a PostgreSQL database is shared with any number of them.
    pub async fn open(&self) -> Result<Arc<dyn Store>, StoreError> {
        Ok(match self {
            Location::Sqlite(path) => Arc::new(sqlite::SqliteStore::open(path).await?),
            Location::Postgres(url) => Arc::new(postgres::PgStore::open(url).await?),
        })
    }

    /// The store for an administrative command beside a running server.
    pub async fn open_beside_server(&self) -> Result<Arc<dyn Store>, StoreError> {
        Ok(match self {
            Location::Sqlite(path) => Arc::new(sqlite::SqliteStore::open_beside_server(path).await?),
            Location::Postgres(url) => Arc::new(postgres::PgStore::open_beside_server(url).await?),
        })
    }
}

impl std::fmt::Display for Location {
    /// For logs: a URL's password is never written out.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Sqlite(path) => write!(f, "{}", path.display()),
            Location::Postgres(url) => f.write_str(&redacted(url)),
        }
    }
}

/// `url` with the password of its user part replaced by `***`.
pub fn redacted(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else { return url.to_owned() };
    let authority_end = rest.find(['/', '?']).unwrap_or(rest.len());
    let (authority, tail) = rest.split_at(authority_end);
    match authority.rsplit_once('@') {
        Some((user, host)) if user.contains(':') => {
            let name = user.split_once(':').map_or(user, |(n, _)| n);
            format!("{scheme}://{name}:***@{host}{tail}")
        }
        _ => url.to_owned(),
    }
}

/// A `studies` row of either backend (both schemas give the same columns
/// the same meaning; only their SQL types differ).
pub(crate) fn study_row<'r, R>(r: &'r R) -> Result<StudyRow, StoreError>
where
    R: sqlx::Row,
    &'r str: sqlx::ColumnIndex<R>,
    i32: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    i64: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    String: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    Vec<u8>: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
{
    let state: i32 = r.try_get("state")?;
    Ok(StudyRow {
        id: r.try_get("id")?,
        owner: r.try_get("owner")?,
        state: State::try_from(state).map_err(|_| StoreError::BadState(state))?,
        priority: r.try_get("priority")?,
        request_id: r.try_get("request_id")?,
        spec: r.try_get("spec")?,
        create_time: r.try_get("create_time")?,
        start_time: r.try_get("start_time")?,
        end_time: r.try_get("end_time")?,
        steps_done: r.try_get::<i64, _>("steps_done")? as u64,
        total_steps: r.try_get::<i64, _>("total_steps")? as u64,
        attempts: r.try_get::<i64, _>("attempts")? as u32,
        error: r.try_get("error")?,
        summary: r.try_get("summary")?,
    })
}

/// A `windows` row of either backend.
pub(crate) fn window_row<'r, R>(r: &'r R) -> Result<StoredWindow, StoreError>
where
    R: sqlx::Row,
    &'r str: sqlx::ColumnIndex<R>,
    i32: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    i64: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    String: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    Vec<u8>: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
{
    Ok(StoredWindow {
        first_step: r.try_get::<i64, _>("first_step")? as u64,
        end_step: r.try_get::<i64, _>("end_step")? as u64,
        body: r.try_get("body")?,
    })
}

pub type StoreFuture<'a, T> = Pin<Box<dyn Future<Output = Result<T, StoreError>> + Send + 'a>>;

/// Persistent studies and windows.
pub trait Store: Send + Sync + 'static {
    /// Stores a new QUEUED study and gives it its id.
    fn insert(&self, new: NewStudy) -> StoreFuture<'_, StudyRow>;
    fn get(&self, id: StudyId) -> StoreFuture<'_, Option<StudyRow>>;
    /// The study `owner` created with `request_id` (request ids are per owner).
    fn by_request_id<'a>(&'a self, owner: &'a str, request_id: &'a str) -> StoreFuture<'a, Option<StudyRow>>;
    fn list(&self, query: ListQuery) -> StoreFuture<'_, Vec<StudyRow>>;
    /// QUEUED and RUNNING studies, oldest first: the queue after a restart.
    fn unfinished(&self) -> StoreFuture<'_, Vec<StudyRow>>;
    /// Marks a study RUNNING for one more attempt.
    fn start(&self, id: StudyId, time: Nanos) -> StoreFuture<'_, StudyRow>;
    /// Puts a study back in the queue; its stored windows stay.
    fn requeue(&self, id: StudyId, fence: Fence) -> StoreFuture<'_, ()>;
    /// Stores a window and advances `steps_done` to its end, atomically.
    fn put_window(&self, id: StudyId, fence: Fence, window: StoredWindow) -> StoreFuture<'_, ()>;
    /// Up to `limit` stored windows that end after `from_step`, in step order.
    fn windows(&self, id: StudyId, from_step: u64, limit: u32) -> StoreFuture<'_, Vec<StoredWindow>>;
    /// The stored window starting at `first_step`.
    fn window_at(&self, id: StudyId, first_step: u64) -> StoreFuture<'_, Option<StoredWindow>>;
    /// Records a final state.
    fn finish(&self, id: StudyId, fence: Fence, outcome: Outcome, time: Nanos) -> StoreFuture<'_, ()>;
    /// Deletes a study and its windows; false if there was none.
    fn delete(&self, id: StudyId) -> StoreFuture<'_, bool>;
    /// Whether the store takes writes now: a small write, rolled back. The
    /// queue asks this while the store is failing, to know when to go on.
    fn probe(&self) -> StoreFuture<'_, ()>;
    /// Stores a new bearer token's hash.
    fn insert_token(&self, new: NewToken) -> StoreFuture<'_, TokenRow>;
    /// The token whose text hashes to `hash`, revoked or not.
    fn token_by_hash<'a>(&'a self, hash: &'a [u8; 32]) -> StoreFuture<'a, Option<TokenRow>>;
    /// Every token, oldest first.
    fn tokens(&self) -> StoreFuture<'_, Vec<TokenRow>>;
    /// Marks a token revoked; false if there is no such token or it already was.
    fn revoke_token(&self, id: i64, time: Nanos) -> StoreFuture<'_, bool>;
    /// Flushes and closes.
    fn close(&self) -> StoreFuture<'_, ()>;
    /// How many studies are in each state (states without one left out).
    fn counts(&self) -> StoreFuture<'_, Vec<(State, u64)>>;
    /// The claims of a store that several servers share (`None`: this
    /// server is the database's only one, and its queue lives in memory).
    fn claims(&self) -> Option<&dyn claims::Claims> {
        None
    }
    /// The parts of studies split over the servers of a shared store.
    fn parts(&self) -> Option<&dyn parts::Parts> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_db_setting_names_its_backend() {
        assert_eq!(Location::of(Path::new("/var/lib/rmuq/rmuq.db")), Location::Sqlite("/var/lib/rmuq/rmuq.db".into()));
        assert_eq!(Location::of(Path::new("sqlite:///tmp/a.db")), Location::Sqlite("/tmp/a.db".into()));
        let url = "postgresql://rmuq:secret@db.lab:5432/rmuq?sslmode=require";
        assert_eq!(Location::of(Path::new(url)), Location::Postgres(url.into()));
        assert_eq!(Location::of(Path::new(url)).to_string(), "postgresql://rmuq:***@db.lab:5432/rmuq?sslmode=require");
        assert_eq!(redacted("postgres://rmuq@db/rmuq"), "postgres://rmuq@db/rmuq");
        assert_eq!(redacted("postgres:///rmuq?host=/run/postgresql"), "postgres:///rmuq?host=/run/postgresql");
    }
}
