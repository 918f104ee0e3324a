//! The embedded store: one SQLite file, in WAL mode.
//!
//! WAL lets watchers read while a study writes; `synchronous = FULL` makes a
//! committed window survive a power cut, not only a killed process, because
//! a window is streamed (and so seen) right after its commit. The schema is
//! in `server/migrations/`, applied on open, so a new file needs no set-up.
//! The statements it shares with PostgreSQL are written once
//! (`statements.rs`); this file holds the file, its lock and its limit.
//!
//! One server per file: each requeues the studies it finds running, so two
//! servers on one file would rerun each other's work. [`SqliteStore::open`]
//! takes an advisory lock on `<db>.lock` and holds it until
//! [`Store::close`]; a second server is refused with the file's name.
//!
//! [`SqliteStore::limit_pages`] caps the file's size (SQLite's
//! `max_page_count`, a setting of each connection): a write past it fails
//! exactly as on a full disk, which is how the server's recovery from a full
//! disk is tested without root.

use std::fs::{File, TryLockError};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rmuq_proto::v1::State;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous};

use super::statements::Backend;
use super::{
    Fence, ListQuery, Nanos, NewStudy, NewToken, Outcome, Store, StoreError, StoreFuture, StoredWindow, StudyId,
    StudyRow, TokenRow,
};

/// A [`Store`] in a SQLite database file.
#[derive(Clone, Debug)]
pub struct SqliteStore {
    pool: SqlitePool,
    /// The `max_page_count` of every connection; 0 for SQLite's own maximum.
    page_limit: Arc<AtomicU64>,
    /// The advisory lock on `<db>.lock`, released by `close`.
    lock: Arc<Mutex<Option<File>>>,
}

/// Connections in the pool; [`SqliteStore::limit_pages`] reaches each one.
const MAX_CONNECTIONS: u32 = 4;
/// SQLite's largest `max_page_count` (it clamps larger values to its build's own).
const NO_PAGE_LIMIT: u64 = 4_294_967_294;

impl SqliteStore {
    /// Opens (creating if needed) the database at `path` and brings its schema up to date.
    /// Refused with [`StoreError::Locked`] while another server holds the file.
    pub async fn open(path: &Path) -> Result<SqliteStore, StoreError> {
        SqliteStore::open_with(path, true).await
    }

    /// Opens the database for an administrative command (`rmuq-server token`)
    /// that may run while a server holds it. It takes no lock: the lock keeps
    /// two servers from requeueing each other's studies, and such a command
    /// never touches studies; SQLite serializes its few writes.
    pub async fn open_beside_server(path: &Path) -> Result<SqliteStore, StoreError> {
        SqliteStore::open_with(path, false).await
    }

    async fn open_with(path: &Path, locked: bool) -> Result<SqliteStore, StoreError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| StoreError::Db(sqlx::Error::Io(e)))?;
        }
        let lock = if locked { Some(lock(path).await?) } else { None };
        let page_limit = Arc::new(AtomicU64::new(0));
        let limit = page_limit.clone();
        let options = SqliteConnectOptions::from_str("sqlite:")?
            .filename(path)
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Full)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(10));
        let pool = SqlitePoolOptions::new()
            .max_connections(MAX_CONNECTIONS)
            .after_connect(move |conn, _| {
                let pages = limit.load(Ordering::Relaxed);
                Box::pin(async move {
                    if pages > 0 {
                        set_max_page_count(conn, pages).await?;
                    }
                    Ok(())
                })
            })
            .connect_with(options)
            .await?;
        sqlx::migrate!("./migrations").run(&pool).await?;
        Ok(SqliteStore { pool, page_limit, lock: Arc::new(Mutex::new(lock)) })
    }

    /// Caps the database at `pages` pages (never below its current size), or
    /// lifts the cap with `None`, on every connection, open or future. A
    /// write that needs more pages fails with SQLite's "database or disk is
    /// full", as on a full disk.
    pub async fn limit_pages(&self, pages: Option<u64>) -> Result<(), StoreError> {
        let pages = pages.unwrap_or(NO_PAGE_LIMIT).max(1);
        self.page_limit.store(pages, Ordering::Relaxed);
        // Holding every connection at once reaches each live one exactly once;
        // connections opened later read `page_limit` in `after_connect`.
        let mut held = Vec::new();
        for _ in 0..MAX_CONNECTIONS {
            let mut conn = self.pool.acquire().await?;
            set_max_page_count(&mut conn, pages).await?;
            held.push(conn);
        }
        Ok(())
    }
}

async fn set_max_page_count(conn: &mut sqlx::SqliteConnection, pages: u64) -> Result<(), sqlx::Error> {
    sqlx::raw_sql(sqlx::AssertSqlSafe(format!("PRAGMA max_page_count = {pages}"))).execute(conn).await?;
    Ok(())
}

/// The lock file of the database at `db`.
pub fn lock_path(db: &Path) -> PathBuf {
    let mut name = db.as_os_str().to_owned();
    name.push(".lock");
    PathBuf::from(name)
}

/// How long a held lock is tried again before the file is called locked.
///
/// A lock just released may still be held for a moment: a child that this
/// process forks holds a copy of every open descriptor, the lock's too, until
/// it executes its program. A store closed and reopened in one process that
/// also starts programs (a test suite, an embedding application) would
/// otherwise be refused its own file now and then.
const LOCK_PATIENCE: Duration = Duration::from_secs(2);

/// Takes the advisory lock beside `db`, or says who holds it.
async fn lock(db: &Path) -> Result<File, StoreError> {
    let path = lock_path(db);
    let io = |e| StoreError::Db(sqlx::Error::Io(e));
    let file = File::options().create(true).truncate(false).write(true).open(&path).map_err(io)?;
    let deadline = std::time::Instant::now() + LOCK_PATIENCE;
    loop {
        match file.try_lock() {
            Ok(()) => return Ok(file),
            Err(TryLockError::WouldBlock) if std::time::Instant::now() < deadline => {
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            Err(TryLockError::WouldBlock) => return Err(StoreError::Locked { db: db.to_owned(), lock: path }),
            Err(TryLockError::Error(e)) => return Err(io(e)),
        }
    }
}

impl SqliteStore {
    fn backend(&self) -> Backend<'_> {
        Backend::Sqlite(&self.pool)
    }
}

impl Store for SqliteStore {
    shared_statements!();

    fn probe(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            // A page's worth of new data, so that a full file fails the probe
            // as it fails a window; rolled back, so nothing stays.
            let mut tx = self.pool.begin().await?;
            sqlx::query(
                "INSERT INTO main.studies (owner, state, priority, request_id, spec, create_time, total_steps) \
                         VALUES ('', 0, 0, '', zeroblob(8192), 0, 0)",
            )
            .execute(&mut *tx)
            .await?;
            tx.rollback().await?;
            Ok(())
        })
    }

    fn close(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            self.pool.close().await;
            // Dropping the file releases the lock for the next server.
            self.lock.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).take();
            Ok(())
        })
    }
}

/// What every backend must do is tested on both in
/// `server/tests/server/store_conformance.rs`; here, what only SQLite has.
#[cfg(test)]
mod tests {
    use super::*;

    fn new_study(owner: &str, request_id: &str) -> NewStudy {
        NewStudy {
            owner: owner.into(),
            priority: 0,
            request_id: request_id.into(),
            spec: vec![1, 2, 3],
            total_steps: 11,
            sample_steps: 22,
            create_time: 5,
        }
    }

    async fn store() -> (tempfile::TempDir, SqliteStore) {
        let dir = tempfile::tempdir().unwrap();
        let store = SqliteStore::open(&dir.path().join("sub/rmuq.db")).await.unwrap();
        (dir, store)
    }

    #[tokio::test]
    async fn a_second_store_on_one_file_is_refused_until_the_first_closes() {
        let (dir, store) = store().await;
        let path = dir.path().join("sub/rmuq.db");
        let refused = SqliteStore::open(&path).await.unwrap_err();
        assert!(matches!(&refused, StoreError::Locked { db, .. } if db == &path), "{refused}");
        assert!(refused.to_string().contains(&path.display().to_string()), "{refused}");
        store.close().await.unwrap();
        SqliteStore::open(&path).await.unwrap().close().await.unwrap();
    }

    #[tokio::test]
    async fn a_lock_released_a_moment_later_is_waited_for() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rmuq.db");
        // Another holder of the lock, as a forked child not yet executed is.
        let holder = File::options().create(true).truncate(false).write(true).open(lock_path(&path)).unwrap();
        holder.lock().unwrap();
        let release = tokio::spawn(async move {
            tokio::time::sleep(LOCK_PATIENCE / 4).await;
            drop(holder);
        });
        SqliteStore::open(&path).await.unwrap().close().await.unwrap();
        release.await.unwrap();
    }

    #[tokio::test]
    async fn a_page_limit_fails_writes_like_a_full_disk_and_lifting_it_heals() {
        let (_dir, store) = store().await;
        let row = store.insert(new_study("ann", "")).await.unwrap();
        store.probe().await.unwrap();
        store.limit_pages(Some(1)).await.unwrap();
        let big = || StoredWindow { first_step: 0, end_step: 1, body: vec![7; 64 << 10] };
        let full = store.put_window(row.id, Fence::Attempt(row.attempts), big()).await.unwrap_err();
        assert!(full.to_string().contains("full"), "{full}");
        assert!(store.probe().await.is_err());
        assert_eq!(store.get(row.id).await.unwrap().unwrap().steps_done, 0, "a failed write changes nothing");
        store.limit_pages(None).await.unwrap();
        store.probe().await.unwrap();
        store.put_window(row.id, Fence::Attempt(row.attempts), big()).await.unwrap();
        assert_eq!(store.get(row.id).await.unwrap().unwrap().steps_done, 1);
        assert_eq!(
            store.list(ListQuery { limit: 10, ..Default::default() }).await.unwrap().len(),
            1,
            "probes leave nothing"
        );
    }
}
