//! The statements both backends run, written once: each text with
//! PostgreSQL's `$n` placeholders (SQLite's `?n` are made from them), and
//! the code that binds and reads it, compiled for each backend's pool.
//!
//! The two schemas give the columns they share the same meaning, so one
//! text serves both. Where they differ, the statement says so, and the
//! difference is always the same one: only a store that several servers
//! share keeps what sharing needs ([`Backend::is_shared`]): a study's
//! `sample_steps` (its owner's work limit is counted in the database), who
//! holds a running study and until when (`holder`, `lease_until`), and the
//! `parts` of split studies. One server keeps those in its queue, so its
//! SQLite schema has no such columns.

use rmuq_proto::v1::State;
use sqlx::postgres::PgPool;
use sqlx::sqlite::SqlitePool;
use sqlx::{AssertSqlSafe, Row};

use super::{
    Fence, ListQuery, Nanos, NewStudy, NewToken, Outcome, StoreError, StoredWindow, StudyId, StudyRow, TokenRow,
    counts_of, fence_condition, fenced, study_row, window_row,
};

pub(crate) const COLUMNS: &str = "id, owner, state, priority, request_id, spec, create_time, start_time, end_time, \
                                  steps_done, total_steps, attempts, error, summary";
const TOKEN_COLUMNS: &str = "id, owner, admin, create_time, revoke_time";

/// The [`super::Store`] methods whose statements both backends share, each
/// handed to [`Backend`]; used inside each backend's `impl Store`, which
/// has a `backend()` method.
macro_rules! shared_statements {
    () => {
        fn insert(&self, new: NewStudy) -> StoreFuture<'_, StudyRow> {
            Box::pin(self.backend().insert(new))
        }

        fn get(&self, id: StudyId) -> StoreFuture<'_, Option<StudyRow>> {
            Box::pin(self.backend().get(id))
        }

        fn by_request_id<'a>(&'a self, owner: &'a str, request_id: &'a str) -> StoreFuture<'a, Option<StudyRow>> {
            Box::pin(self.backend().by_request_id(owner, request_id))
        }

        fn list(&self, q: ListQuery) -> StoreFuture<'_, Vec<StudyRow>> {
            Box::pin(self.backend().list(q))
        }

        fn unfinished(&self) -> StoreFuture<'_, Vec<StudyRow>> {
            Box::pin(self.backend().unfinished())
        }

        fn start(&self, id: StudyId, time: Nanos) -> StoreFuture<'_, StudyRow> {
            Box::pin(self.backend().start(id, time))
        }

        fn requeue(&self, id: StudyId, fence: Fence) -> StoreFuture<'_, ()> {
            Box::pin(self.backend().requeue(id, fence))
        }

        fn put_window(&self, id: StudyId, fence: Fence, w: StoredWindow) -> StoreFuture<'_, ()> {
            Box::pin(self.backend().put_window(id, fence, w))
        }

        fn windows(&self, id: StudyId, from_step: u64, limit: u32) -> StoreFuture<'_, Vec<StoredWindow>> {
            Box::pin(self.backend().windows(id, from_step, limit))
        }

        fn window_at(&self, id: StudyId, first_step: u64) -> StoreFuture<'_, Option<StoredWindow>> {
            Box::pin(self.backend().window_at(id, first_step))
        }

        fn finish(&self, id: StudyId, fence: Fence, outcome: Outcome, time: Nanos) -> StoreFuture<'_, ()> {
            Box::pin(self.backend().finish(id, fence, outcome, time))
        }

        fn delete(&self, id: StudyId) -> StoreFuture<'_, bool> {
            Box::pin(self.backend().delete(id))
        }

        fn insert_token(&self, new: NewToken) -> StoreFuture<'_, TokenRow> {
            Box::pin(self.backend().insert_token(new))
        }

        fn token_by_hash<'a>(&'a self, hash: &'a [u8; 32]) -> StoreFuture<'a, Option<TokenRow>> {
            Box::pin(self.backend().token_by_hash(hash))
        }

        fn tokens(&self) -> StoreFuture<'_, Vec<TokenRow>> {
            Box::pin(self.backend().tokens())
        }

        fn revoke_token(&self, id: i64, time: Nanos) -> StoreFuture<'_, bool> {
            Box::pin(self.backend().revoke_token(id, time))
        }

        fn counts(&self) -> StoreFuture<'_, Vec<(State, u64)>> {
            Box::pin(self.backend().counts())
        }
    };
}

/// The pool of either backend, for the statements they share.
#[derive(Clone, Copy)]
pub(crate) enum Backend<'a> {
    /// One server's file.
    Sqlite(&'a SqlitePool),
    /// A database any number of servers share.
    Postgres(&'a PgPool),
}

/// Runs `$body` with `$pool` bound to the backend's own pool: the same
/// code, type-checked once for each backend.
macro_rules! on_pool {
    ($backend:expr, $pool:ident => $body:expr) => {
        match $backend {
            Backend::Sqlite($pool) => $body,
            Backend::Postgres($pool) => $body,
        }
    };
}

/// A `tokens` row of either backend.
fn token_of<'r, R>(r: &'r R) -> Result<TokenRow, StoreError>
where
    R: Row,
    &'r str: sqlx::ColumnIndex<R>,
    bool: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    i64: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    String: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
{
    Ok(TokenRow {
        id: r.try_get("id")?,
        owner: r.try_get("owner")?,
        admin: r.try_get("admin")?,
        create_time: r.try_get("create_time")?,
        revoke_time: r.try_get("revoke_time")?,
    })
}

impl<'a> Backend<'a> {
    /// Whether this is a store that several servers share, whose schema
    /// keeps claims and parts (see the module's documentation).
    pub(crate) fn is_shared(self) -> bool {
        matches!(self, Backend::Postgres(_))
    }

    /// `text`, written with `$n` placeholders, in this backend's dialect.
    fn sql(self, text: &str) -> AssertSqlSafe<String> {
        AssertSqlSafe(match self {
            Backend::Sqlite(_) => text.replace('$', "?"),
            Backend::Postgres(_) => text.to_owned(),
        })
    }

    pub(crate) async fn insert(self, new: NewStudy) -> Result<StudyRow, StoreError> {
        // One statement: once it commits, the acknowledgement cannot fail.
        // A shared store keeps the sample-steps, for its owners' limits.
        let (column, value) = if self.is_shared() { (", sample_steps", ", $8") } else { ("", "") };
        let sql = self.sql(&format!(
            "INSERT INTO studies (owner, state, priority, request_id, spec, create_time, total_steps{column}) \
             VALUES ($1, $2, $3, $4, $5, $6, $7{value}) RETURNING {COLUMNS}"
        ));
        on_pool!(self, pool => {
            let query = sqlx::query(sql)
                .bind(&new.owner)
                .bind(State::Queued as i32)
                .bind(new.priority)
                .bind(&new.request_id)
                .bind(&new.spec)
                .bind(new.create_time)
                .bind(new.total_steps as i64);
            let query = if self.is_shared() { query.bind(new.sample_steps as i64) } else { query };
            study_row(&query.fetch_one(pool).await?)
        })
    }

    pub(crate) async fn get(self, id: StudyId) -> Result<Option<StudyRow>, StoreError> {
        let sql = self.sql(&format!("SELECT {COLUMNS} FROM studies WHERE id = $1"));
        on_pool!(self, pool => {
            sqlx::query(sql).bind(id).fetch_optional(pool).await?.as_ref().map(study_row).transpose()
        })
    }

    pub(crate) async fn by_request_id(self, owner: &str, request_id: &str) -> Result<Option<StudyRow>, StoreError> {
        let sql = self.sql(&format!("SELECT {COLUMNS} FROM studies WHERE owner = $1 AND request_id = $2"));
        on_pool!(self, pool => {
            let row = sqlx::query(sql).bind(owner).bind(request_id).fetch_optional(pool).await?;
            row.as_ref().map(study_row).transpose()
        })
    }

    pub(crate) async fn list(self, q: ListQuery) -> Result<Vec<StudyRow>, StoreError> {
        // Typed placeholders: PostgreSQL cannot infer the type of a bare NULL.
        let sql = self.sql(&format!(
            "SELECT {COLUMNS} FROM studies \
             WHERE (CAST($1 AS BIGINT) IS NULL OR id < $1) AND (CAST($2 AS INTEGER) IS NULL OR state = $2) \
             AND (CAST($3 AS TEXT) IS NULL OR owner = $3) ORDER BY id DESC LIMIT $4"
        ));
        on_pool!(self, pool => {
            let rows = sqlx::query(sql)
                .bind(q.before)
                .bind(q.state.map(|s| s as i32))
                .bind(q.owner)
                .bind(i64::from(q.limit))
                .fetch_all(pool)
                .await?;
            rows.iter().map(study_row).collect()
        })
    }

    pub(crate) async fn unfinished(self) -> Result<Vec<StudyRow>, StoreError> {
        let sql = self.sql(&format!("SELECT {COLUMNS} FROM studies WHERE state IN ($1, $2) ORDER BY id ASC"));
        on_pool!(self, pool => {
            let rows =
                sqlx::query(sql).bind(State::Queued as i32).bind(State::Running as i32).fetch_all(pool).await?;
            rows.iter().map(study_row).collect()
        })
    }

    pub(crate) async fn start(self, id: StudyId, time: Nanos) -> Result<StudyRow, StoreError> {
        let sql = self.sql(&format!(
            "UPDATE studies SET state = $2, start_time = $3, attempts = attempts + 1 WHERE id = $1 \
             RETURNING {COLUMNS}"
        ));
        on_pool!(self, pool => {
            let row = sqlx::query(sql).bind(id).bind(State::Running as i32).bind(time).fetch_optional(pool);
            row.await?.as_ref().map(study_row).transpose()?.ok_or(StoreError::Missing(id))
        })
    }

    pub(crate) async fn requeue(self, id: StudyId, fence: Fence) -> Result<(), StoreError> {
        // On a shared store the study is nobody's once queued again.
        let release = if self.is_shared() { ", holder = NULL, lease_until = NULL" } else { "" };
        let sql = self.sql(&format!(
            "UPDATE studies SET state = $2{release} WHERE id = $1 AND {}",
            fence_condition("CAST($3 AS BIGINT)")
        ));
        on_pool!(self, pool => {
            let done = sqlx::query(sql).bind(id).bind(State::Queued as i32).bind(fence.code()).execute(pool).await?;
            fenced(id, done.rows_affected())
        })
    }

    pub(crate) async fn put_window(self, id: StudyId, fence: Fence, w: StoredWindow) -> Result<(), StoreError> {
        // The fenced update first: on PostgreSQL it locks the study's row,
        // so a claim that takes the study over waits for this window or
        // fences it.
        let update = self.sql(&format!(
            "UPDATE studies SET steps_done = $2 WHERE id = $1 AND {}",
            fence_condition("CAST($3 AS BIGINT)")
        ));
        let insert = self.sql("INSERT INTO windows (study_id, first_step, end_step, body) VALUES ($1, $2, $3, $4)");
        on_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            let done =
                sqlx::query(update).bind(id).bind(w.end_step as i64).bind(fence.code()).execute(&mut *tx).await?;
            fenced(id, done.rows_affected())?;
            sqlx::query(insert)
                .bind(id)
                .bind(w.first_step as i64)
                .bind(w.end_step as i64)
                .bind(&w.body)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(())
        })
    }

    pub(crate) async fn windows(
        self,
        id: StudyId,
        from_step: u64,
        limit: u32,
    ) -> Result<Vec<StoredWindow>, StoreError> {
        let sql = self.sql(
            "SELECT first_step, end_step, body FROM windows WHERE study_id = $1 AND end_step > $2 \
             ORDER BY first_step LIMIT $3",
        );
        on_pool!(self, pool => {
            let rows =
                sqlx::query(sql).bind(id).bind(from_step as i64).bind(i64::from(limit)).fetch_all(pool).await?;
            rows.iter().map(window_row).collect()
        })
    }

    pub(crate) async fn window_at(self, id: StudyId, first_step: u64) -> Result<Option<StoredWindow>, StoreError> {
        let sql = self.sql("SELECT first_step, end_step, body FROM windows WHERE study_id = $1 AND first_step = $2");
        on_pool!(self, pool => {
            let row = sqlx::query(sql).bind(id).bind(first_step as i64).fetch_optional(pool).await?;
            row.as_ref().map(window_row).transpose()
        })
    }

    pub(crate) async fn finish(
        self,
        id: StudyId,
        fence: Fence,
        outcome: Outcome,
        time: Nanos,
    ) -> Result<(), StoreError> {
        let state = outcome.state() as i32;
        let (error, summary) = match outcome {
            Outcome::Succeeded(s) => (None, Some(s)),
            Outcome::Failed(e) | Outcome::Cancelled(e) => (Some(e), None),
        };
        // On a shared store the lease ends with the study; the holder stays:
        // the server that ran the study, for the record.
        let release = if self.is_shared() { ", lease_until = NULL" } else { "" };
        let update = self.sql(&format!(
            "UPDATE studies SET state = $2, end_time = $3, error = $4, summary = $5{release} WHERE id = $1 AND {}",
            fence_condition("CAST($6 AS BIGINT)")
        ));
        // A split study's parts and their windows go with its end: a part
        // still running somewhere is fenced at its next write.
        let parts = self.is_shared().then(|| self.sql("DELETE FROM parts WHERE study_id = $1"));
        on_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            let done = sqlx::query(update)
                .bind(id)
                .bind(state)
                .bind(time)
                .bind(error)
                .bind(summary)
                .bind(fence.code())
                .execute(&mut *tx)
                .await?;
            fenced(id, done.rows_affected())?;
            if let Some(parts) = parts {
                sqlx::query(parts).bind(id).execute(&mut *tx).await?;
            }
            tx.commit().await?;
            Ok(())
        })
    }

    pub(crate) async fn delete(self, id: StudyId) -> Result<bool, StoreError> {
        let sql = self.sql("DELETE FROM studies WHERE id = $1");
        on_pool!(self, pool => {
            let done = sqlx::query(sql).bind(id).execute(pool).await?;
            Ok(done.rows_affected() > 0)
        })
    }

    pub(crate) async fn insert_token(self, new: NewToken) -> Result<TokenRow, StoreError> {
        let sql = self.sql(&format!(
            "INSERT INTO tokens (hash, owner, admin, create_time) VALUES ($1, $2, $3, $4) RETURNING {TOKEN_COLUMNS}"
        ));
        on_pool!(self, pool => {
            let row = sqlx::query(sql)
                .bind(&new.hash[..])
                .bind(&new.owner)
                .bind(new.admin)
                .bind(new.create_time)
                .fetch_one(pool)
                .await?;
            token_of(&row)
        })
    }

    pub(crate) async fn token_by_hash(self, hash: &[u8; 32]) -> Result<Option<TokenRow>, StoreError> {
        let sql = self.sql(&format!("SELECT {TOKEN_COLUMNS} FROM tokens WHERE hash = $1"));
        on_pool!(self, pool => {
            sqlx::query(sql).bind(&hash[..]).fetch_optional(pool).await?.as_ref().map(token_of).transpose()
        })
    }

    pub(crate) async fn tokens(self) -> Result<Vec<TokenRow>, StoreError> {
        let sql = self.sql(&format!("SELECT {TOKEN_COLUMNS} FROM tokens ORDER BY id"));
        on_pool!(self, pool => sqlx::query(sql).fetch_all(pool).await?.iter().map(token_of).collect())
    }

    pub(crate) async fn revoke_token(self, id: i64, time: Nanos) -> Result<bool, StoreError> {
        let sql = self.sql("UPDATE tokens SET revoke_time = $2 WHERE id = $1 AND revoke_time IS NULL");
        on_pool!(self, pool => {
            let done = sqlx::query(sql).bind(id).bind(time).execute(pool).await?;
            Ok(done.rows_affected() > 0)
        })
    }

    pub(crate) async fn counts(self) -> Result<Vec<(State, u64)>, StoreError> {
        let sql = self.sql("SELECT state, count(*) AS n FROM studies GROUP BY state");
        on_pool!(self, pool => {
            let rows = sqlx::query(sql).fetch_all(pool).await?;
            counts_of(rows.iter().map(|r| Ok((r.try_get::<i32, _>("state")?, r.try_get::<i64, _>("n")?))))
        })
    }
}
