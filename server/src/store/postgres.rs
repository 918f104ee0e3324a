//! The shared store: a PostgreSQL database, for a lab whose servers outgrow
//! one machine's SQLite file.
//!
//! It keeps the same promises as [`super::sqlite`] behind the same trait:
//! an acknowledged create is one committed statement, a window and the
//! study's `steps_done` move together in one transaction. The schema is in
//! `server/migrations-postgres/`, applied on open.
//!
//! Until studies are claimed with leases (docs/server.md, "Several servers
//! on one PostgreSQL"), one server per database: each requeues the studies
//! it finds running, so two would rerun each other's work.
//! [`PgStore::open`] takes a session-level advisory lock on a connection
//! of its own and holds it until [`Store::close`]; a second server is
//! refused. The lock goes with the session, so a server that dies frees
//! the database as soon as PostgreSQL notices its connection is gone; by
//! the same rule a restart of PostgreSQL ends it, and the running server
//! goes on without it until its own next start.

use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

use rmuq_proto::v1::State;
use sqlx::postgres::{PgConnectOptions, PgConnection, PgPool, PgPoolOptions, PgRow};
use sqlx::{ConnectOptions, Connection, Row};
use tokio::sync::Mutex;

use super::{
    ListQuery, Nanos, NewStudy, NewToken, Outcome, Store, StoreError, StoreFuture, StoredWindow, StudyId, StudyRow,
    TokenRow, study_row, window_row,
};

/// The advisory lock's key: "rmuq" in ASCII, so that it is recognisable in `pg_locks`.
const LOCK_KEY: i64 = 0x726d_7571;
const MAX_CONNECTIONS: u32 = 8;

const COLUMNS: &str = "id, owner, state, priority, request_id, spec, create_time, start_time, end_time, \
                       steps_done, total_steps, attempts, error, summary";
const TOKEN_COLUMNS: &str = "id, owner, admin, create_time, revoke_time";

/// A [`Store`] in a PostgreSQL database.
#[derive(Clone, Debug)]
pub struct PgStore {
    pool: PgPool,
    /// The connection that holds the advisory lock, dropped by `close`.
    lock: Arc<Mutex<Option<PgConnection>>>,
}

impl PgStore {
    /// Connects to the database at `url` (`postgres://…`), brings its schema
    /// up to date and takes the one-server lock. Refused with
    /// [`StoreError::InUse`] while another server holds it.
    pub async fn open(url: &str) -> Result<PgStore, StoreError> {
        PgStore::open_with(url, true).await
    }

    /// Connects for an administrative command (`rmuq-server token`) that
    /// may run while a server holds the database: no lock, as for SQLite.
    pub async fn open_beside_server(url: &str) -> Result<PgStore, StoreError> {
        PgStore::open_with(url, false).await
    }

    async fn open_with(url: &str, locked: bool) -> Result<PgStore, StoreError> {
        let options = PgConnectOptions::from_str(url)?.application_name("rmuq-server");
        let lock = if locked { Some(take_lock(&options, url).await?) } else { None };
        let pool = PgPoolOptions::new()
            .max_connections(MAX_CONNECTIONS)
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(options)
            .await?;
        sqlx::migrate!("./migrations-postgres").run(&pool).await?;
        Ok(PgStore { pool, lock: Arc::new(Mutex::new(lock)) })
    }
}

async fn take_lock(options: &PgConnectOptions, url: &str) -> Result<PgConnection, StoreError> {
    let mut conn = options.connect().await?;
    let taken: bool = sqlx::query_scalar("SELECT pg_try_advisory_lock($1)").bind(LOCK_KEY).fetch_one(&mut conn).await?;
    if taken { Ok(conn) } else { Err(StoreError::InUse { db: super::redacted(url) }) }
}

fn token_of(r: &PgRow) -> Result<TokenRow, StoreError> {
    Ok(TokenRow {
        id: r.try_get("id")?,
        owner: r.try_get("owner")?,
        admin: r.try_get("admin")?,
        create_time: r.try_get("create_time")?,
        revoke_time: r.try_get("revoke_time")?,
    })
}

impl PgStore {
    async fn get_row(&self, id: StudyId) -> Result<Option<StudyRow>, StoreError> {
        let sql = sqlx::AssertSqlSafe(format!("SELECT {COLUMNS} FROM studies WHERE id = $1"));
        sqlx::query(sql).bind(id).fetch_optional(&self.pool).await?.as_ref().map(study_row).transpose()
    }
}

impl Store for PgStore {
    fn insert(&self, new: NewStudy) -> StoreFuture<'_, StudyRow> {
        Box::pin(async move {
            // One statement: once it commits, the acknowledgement cannot fail.
            let sql = sqlx::AssertSqlSafe(format!(
                "INSERT INTO studies (owner, state, priority, request_id, spec, create_time, total_steps) \
                 VALUES ($1, $2, $3, $4, $5, $6, $7) RETURNING {COLUMNS}"
            ));
            let row = sqlx::query(sql)
                .bind(&new.owner)
                .bind(State::Queued as i32)
                .bind(new.priority)
                .bind(&new.request_id)
                .bind(&new.spec)
                .bind(new.create_time)
                .bind(new.total_steps as i64)
                .fetch_one(&self.pool)
                .await?;
            study_row(&row)
        })
    }

    fn get(&self, id: StudyId) -> StoreFuture<'_, Option<StudyRow>> {
        Box::pin(self.get_row(id))
    }

    fn by_request_id<'a>(&'a self, owner: &'a str, request_id: &'a str) -> StoreFuture<'a, Option<StudyRow>> {
        Box::pin(async move {
            let sql =
                sqlx::AssertSqlSafe(format!("SELECT {COLUMNS} FROM studies WHERE owner = $1 AND request_id = $2"));
            let row = sqlx::query(sql).bind(owner).bind(request_id).fetch_optional(&self.pool).await?;
            row.as_ref().map(study_row).transpose()
        })
    }

    fn list(&self, q: ListQuery) -> StoreFuture<'_, Vec<StudyRow>> {
        Box::pin(async move {
            // Typed placeholders: PostgreSQL cannot infer the type of a bare NULL.
            let sql = sqlx::AssertSqlSafe(format!(
                "SELECT {COLUMNS} FROM studies \
                 WHERE ($1::BIGINT IS NULL OR id < $1) AND ($2::INTEGER IS NULL OR state = $2) \
                 AND ($3::TEXT IS NULL OR owner = $3) ORDER BY id DESC LIMIT $4"
            ));
            let rows = sqlx::query(sql)
                .bind(q.before)
                .bind(q.state.map(|s| s as i32))
                .bind(q.owner)
                .bind(i64::from(q.limit))
                .fetch_all(&self.pool)
                .await?;
            rows.iter().map(study_row).collect()
        })
    }

    fn unfinished(&self) -> StoreFuture<'_, Vec<StudyRow>> {
        Box::pin(async move {
            let sql =
                sqlx::AssertSqlSafe(format!("SELECT {COLUMNS} FROM studies WHERE state IN ($1, $2) ORDER BY id ASC"));
            let rows =
                sqlx::query(sql).bind(State::Queued as i32).bind(State::Running as i32).fetch_all(&self.pool).await?;
            rows.iter().map(study_row).collect()
        })
    }

    fn start(&self, id: StudyId, time: Nanos) -> StoreFuture<'_, StudyRow> {
        Box::pin(async move {
            let sql = sqlx::AssertSqlSafe(format!(
                "UPDATE studies SET state = $2, start_time = $3, attempts = attempts + 1 WHERE id = $1 \
                 RETURNING {COLUMNS}"
            ));
            let row = sqlx::query(sql).bind(id).bind(State::Running as i32).bind(time).fetch_optional(&self.pool);
            row.await?.as_ref().map(study_row).transpose()?.ok_or(StoreError::Missing(id))
        })
    }

    fn requeue(&self, id: StudyId) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            sqlx::query("UPDATE studies SET state = $2 WHERE id = $1")
                .bind(id)
                .bind(State::Queued as i32)
                .execute(&self.pool)
                .await?;
            Ok(())
        })
    }

    fn put_window(&self, id: StudyId, w: StoredWindow) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let mut tx = self.pool.begin().await?;
            sqlx::query("INSERT INTO windows (study_id, first_step, end_step, body) VALUES ($1, $2, $3, $4)")
                .bind(id)
                .bind(w.first_step as i64)
                .bind(w.end_step as i64)
                .bind(&w.body)
                .execute(&mut *tx)
                .await?;
            sqlx::query("UPDATE studies SET steps_done = $2 WHERE id = $1")
                .bind(id)
                .bind(w.end_step as i64)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(())
        })
    }

    fn windows(&self, id: StudyId, from_step: u64, limit: u32) -> StoreFuture<'_, Vec<StoredWindow>> {
        Box::pin(async move {
            let rows = sqlx::query(
                "SELECT first_step, end_step, body FROM windows WHERE study_id = $1 AND end_step > $2 \
                 ORDER BY first_step LIMIT $3",
            )
            .bind(id)
            .bind(from_step as i64)
            .bind(i64::from(limit))
            .fetch_all(&self.pool)
            .await?;
            rows.iter().map(window_row).collect()
        })
    }

    fn window_at(&self, id: StudyId, first_step: u64) -> StoreFuture<'_, Option<StoredWindow>> {
        Box::pin(async move {
            let row =
                sqlx::query("SELECT first_step, end_step, body FROM windows WHERE study_id = $1 AND first_step = $2")
                    .bind(id)
                    .bind(first_step as i64)
                    .fetch_optional(&self.pool)
                    .await?;
            row.as_ref().map(window_row).transpose()
        })
    }

    fn finish(&self, id: StudyId, outcome: Outcome, time: Nanos) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let state = outcome.state() as i32;
            let (error, summary) = match outcome {
                Outcome::Succeeded(s) => (None, Some(s)),
                Outcome::Failed(e) | Outcome::Cancelled(e) => (Some(e), None),
            };
            sqlx::query("UPDATE studies SET state = $2, end_time = $3, error = $4, summary = $5 WHERE id = $1")
                .bind(id)
                .bind(state)
                .bind(time)
                .bind(error)
                .bind(summary)
                .execute(&self.pool)
                .await?;
            Ok(())
        })
    }

    fn delete(&self, id: StudyId) -> StoreFuture<'_, bool> {
        Box::pin(async move {
            let done = sqlx::query("DELETE FROM studies WHERE id = $1").bind(id).execute(&self.pool).await?;
            Ok(done.rows_affected() > 0)
        })
    }

    fn probe(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            // A write, rolled back, to a table of its own (so that no study id
            // is used up): a database that cannot take one (a full disk, a
            // read-only standby, a lost connection) fails it.
            let mut tx = self.pool.begin().await?;
            sqlx::query("INSERT INTO probes (body) VALUES (convert_to(repeat('0', 8192), 'UTF8'))")
                .execute(&mut *tx)
                .await?;
            tx.rollback().await?;
            Ok(())
        })
    }

    fn insert_token(&self, new: NewToken) -> StoreFuture<'_, TokenRow> {
        Box::pin(async move {
            let sql = sqlx::AssertSqlSafe(format!(
                "INSERT INTO tokens (hash, owner, admin, create_time) VALUES ($1, $2, $3, $4) RETURNING {TOKEN_COLUMNS}"
            ));
            let row = sqlx::query(sql)
                .bind(&new.hash[..])
                .bind(&new.owner)
                .bind(new.admin)
                .bind(new.create_time)
                .fetch_one(&self.pool)
                .await?;
            token_of(&row)
        })
    }

    fn token_by_hash<'a>(&'a self, hash: &'a [u8; 32]) -> StoreFuture<'a, Option<TokenRow>> {
        Box::pin(async move {
            let sql = sqlx::AssertSqlSafe(format!("SELECT {TOKEN_COLUMNS} FROM tokens WHERE hash = $1"));
            sqlx::query(sql).bind(&hash[..]).fetch_optional(&self.pool).await?.as_ref().map(token_of).transpose()
        })
    }

    fn tokens(&self) -> StoreFuture<'_, Vec<TokenRow>> {
        Box::pin(async move {
            let sql = sqlx::AssertSqlSafe(format!("SELECT {TOKEN_COLUMNS} FROM tokens ORDER BY id"));
            sqlx::query(sql).fetch_all(&self.pool).await?.iter().map(token_of).collect()
        })
    }

    fn revoke_token(&self, id: i64, time: Nanos) -> StoreFuture<'_, bool> {
        Box::pin(async move {
            let done = sqlx::query("UPDATE tokens SET revoke_time = $2 WHERE id = $1 AND revoke_time IS NULL")
                .bind(id)
                .bind(time)
                .execute(&self.pool)
                .await?;
            Ok(done.rows_affected() > 0)
        })
    }

    fn close(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            self.pool.close().await;
            if let Some(conn) = self.lock.lock().await.take() {
                // Ending the session releases the advisory lock for the next
                // server. A session that already ended (PostgreSQL restarted)
                // holds nothing, so failing to close it is no error.
                let _ = conn.close().await;
            }
            Ok(())
        })
    }
}
