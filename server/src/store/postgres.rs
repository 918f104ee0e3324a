//! The shared store: a PostgreSQL database, for a lab whose servers outgrow
//! one machine's SQLite file.
//!
//! It keeps the same promises as [`super::sqlite`] behind the same trait:
//! an acknowledged create is one committed statement, a window and the
//! study's `steps_done` move together in one transaction; the statements
//! the two share are written once (`statements.rs`), and this file holds
//! what only a shared store has: claims and parts. The schema is in
//! `server/migrations-postgres/`, applied on open.
//!
//! Any number of servers share one database: the queue is its `studies`
//! table, claimed with leases and fenced by attempt ([`super::claims`]), so
//! there is no lock on the database as a whole. Claims are made one at a
//! time (a transaction-scoped advisory lock): per-owner limits and the
//! owners' turns are then exact across servers, and a claim is a few
//! milliseconds, once per study start. `SKIP LOCKED` passes over rows that
//! another transaction holds (a renewal, a finishing write) instead of
//! waiting for them.

use std::str::FromStr;
use std::time::Duration;

use rmuq_proto::v1::State;
use sqlx::Row;
use sqlx::postgres::{PgConnectOptions, PgPool, PgPoolOptions};

use super::claims::{ClaimRequest, Claimed, Claims, Renewal};
use super::parts::{PartClaim, Parts};
use super::statements::{Backend, COLUMNS};
use super::{
    Fence, ListQuery, Nanos, NewStudy, NewToken, Outcome, Store, StoreError, StoreFuture, StoredWindow, StudyId,
    StudyRow, TokenRow, fence_condition, fenced, study_row,
};

/// The claim lock's key: "rmuq" in ASCII, so that it is recognisable in `pg_locks`.
const CLAIM_LOCK: i64 = 0x726d_7571;
const MAX_CONNECTIONS: u32 = 8;

/// A [`Store`] in a PostgreSQL database, shared by any number of servers.
#[derive(Clone, Debug)]
pub struct PgStore {
    pool: PgPool,
}

impl PgStore {
    /// Connects to the database at `url` (`postgres://…`) and brings its
    /// schema up to date (sqlx serializes concurrent migrations itself).
    pub async fn open(url: &str) -> Result<PgStore, StoreError> {
        let options = PgConnectOptions::from_str(url)?.application_name("rmuq-server");
        let pool = PgPoolOptions::new()
            .max_connections(MAX_CONNECTIONS)
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(options)
            .await?;
        sqlx::migrate!("./migrations-postgres").run(&pool).await?;
        Ok(PgStore { pool })
    }

    /// For an administrative command (`rmuq-server token`): the same as
    /// [`PgStore::open`], since servers share the database anyway.
    pub async fn open_beside_server(url: &str) -> Result<PgStore, StoreError> {
        PgStore::open(url).await
    }

    fn backend(&self) -> Backend<'_> {
        Backend::Postgres(&self.pool)
    }
}

impl Store for PgStore {
    shared_statements!();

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

    fn close(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            self.pool.close().await;
            Ok(())
        })
    }

    fn claims(&self) -> Option<&dyn Claims> {
        Some(self)
    }

    fn parts(&self) -> Option<&dyn Parts> {
        Some(self)
    }
}

impl Claims for PgStore {
    fn claim<'a>(&'a self, request: &'a ClaimRequest) -> StoreFuture<'a, Option<Claimed>> {
        Box::pin(async move {
            let (queued, running) = (State::Queued as i32, State::Running as i32);
            let mut tx = self.pool.begin().await?;
            sqlx::query("SELECT pg_advisory_xact_lock($1)").bind(CLAIM_LOCK).execute(&mut *tx).await?;
            // The scheduler's order (crate::scheduler): priority, then the
            // owner served least recently (never: first), then age; owners
            // at their running limit, counted over live leases on every
            // server, are passed over.
            let sql = sqlx::AssertSqlSafe(format!(
                "WITH live AS (SELECT owner, count(*) AS n FROM studies \
                   WHERE state = {running} AND lease_until >= clock_timestamp() GROUP BY owner) \
                 SELECT s.id, s.owner, s.state FROM studies s \
                   LEFT JOIN live ON live.owner = s.owner LEFT JOIN owner_turns t ON t.owner = s.owner \
                 WHERE (s.state = {queued} OR (s.state = {running} AND s.lease_until < clock_timestamp())) \
                   AND ($1::BIGINT = 0 OR coalesce(live.n, 0) < $1::BIGINT) \
                 ORDER BY s.priority DESC, coalesce(t.turn, 0) ASC, s.id ASC \
                 LIMIT 1 FOR UPDATE OF s SKIP LOCKED"
            ));
            let limit = request.max_running_per_owner as i64;
            let Some(next) = sqlx::query(sql).bind(limit).fetch_optional(&mut *tx).await? else {
                tx.rollback().await?;
                return Ok(None);
            };
            let (id, owner): (StudyId, String) = (next.try_get("id")?, next.try_get("owner")?);
            let taken_over = next.try_get::<i32, _>("state")? == running;
            let sql = sqlx::AssertSqlSafe(format!(
                "UPDATE studies SET state = {running}, start_time = $2, attempts = attempts + 1, holder = $3, \
                 lease_until = clock_timestamp() + make_interval(secs => $4) WHERE id = $1 RETURNING {COLUMNS}"
            ));
            let row = sqlx::query(sql)
                .bind(id)
                .bind(request.time)
                .bind(&request.server)
                .bind(request.lease.as_secs_f64())
                .fetch_one(&mut *tx)
                .await?;
            sqlx::query(
                "INSERT INTO owner_turns (owner, turn) VALUES ($1, nextval('owner_turn')) \
                 ON CONFLICT (owner) DO UPDATE SET turn = EXCLUDED.turn",
            )
            .bind(&owner)
            .execute(&mut *tx)
            .await?;
            let row = study_row(&row)?;
            tx.commit().await?;
            Ok(Some(Claimed { row, taken_over }))
        })
    }

    fn renew(&self, id: StudyId, attempt: u32, lease: Duration) -> StoreFuture<'_, Renewal> {
        Box::pin(async move {
            let row = sqlx::query(
                "UPDATE studies SET lease_until = clock_timestamp() + make_interval(secs => $3) \
                 WHERE id = $1 AND attempts = $2 AND state = $4 RETURNING cancel_requested",
            )
            .bind(id)
            .bind(i64::from(attempt))
            .bind(lease.as_secs_f64())
            .bind(State::Running as i32)
            .fetch_optional(&self.pool)
            .await?;
            let row = row.ok_or(StoreError::Fenced(id))?;
            Ok(Renewal { cancel_requested: row.try_get("cancel_requested")? })
        })
    }

    fn request_cancel(&self, id: StudyId) -> StoreFuture<'_, bool> {
        Box::pin(async move {
            let done = sqlx::query("UPDATE studies SET cancel_requested = TRUE WHERE id = $1 AND state = $2")
                .bind(id)
                .bind(State::Running as i32)
                .execute(&self.pool)
                .await?;
            Ok(done.rows_affected() > 0)
        })
    }

    fn release_held_by<'a>(&'a self, server: &'a str) -> StoreFuture<'a, Vec<StudyId>> {
        Box::pin(async move {
            let ids = sqlx::query_scalar(
                "UPDATE studies SET state = $2, holder = NULL, lease_until = NULL \
                 WHERE state = $3 AND holder = $1 RETURNING id",
            )
            .bind(server)
            .bind(State::Queued as i32)
            .bind(State::Running as i32)
            .fetch_all(&self.pool)
            .await?;
            Ok(ids)
        })
    }

    fn queued_by<'a>(&'a self, owner: &'a str) -> StoreFuture<'a, (usize, u64)> {
        Box::pin(async move {
            let row = sqlx::query(
                "SELECT count(*) AS n, coalesce(sum(sample_steps), 0)::BIGINT AS work FROM studies \
                 WHERE owner = $1 AND state = $2",
            )
            .bind(owner)
            .bind(State::Queued as i32)
            .fetch_one(&self.pool)
            .await?;
            let (n, work): (i64, i64) = (row.try_get("n")?, row.try_get("work")?);
            Ok((n as usize, work as u64))
        })
    }
}

impl Parts for PgStore {
    fn split<'a>(&'a self, id: StudyId, parts: &'a [(u32, bool)]) -> StoreFuture<'a, ()> {
        Box::pin(async move {
            let (indices, needs): (Vec<i32>, Vec<bool>) = parts.iter().map(|&(i, n)| (i as i32, n)).unzip();
            sqlx::query(
                "INSERT INTO parts (study_id, part, needs_nominal) \
                 SELECT $1, part, needs FROM unnest($2::INTEGER[], $3::BOOLEAN[]) AS p (part, needs) \
                 ON CONFLICT DO NOTHING",
            )
            .bind(id)
            .bind(&indices)
            .bind(&needs)
            .execute(&self.pool)
            .await?;
            Ok(())
        })
    }

    fn claim_part<'a>(&'a self, server: &'a str, lease: Duration) -> StoreFuture<'a, Option<PartClaim>> {
        Box::pin(async move {
            let (queued, running) = (State::Queued as i32, State::Running as i32);
            let mut tx = self.pool.begin().await?;
            let sql = sqlx::AssertSqlSafe(format!(
                "SELECT p.study_id, p.part, p.needs_nominal, s.spec FROM parts p JOIN studies s ON s.id = p.study_id \
                 WHERE s.state IN ({queued}, {running}) AND NOT p.done \
                   AND (p.holder IS NULL OR p.lease_until < clock_timestamp()) \
                   AND (NOT p.needs_nominal OR EXISTS \
                     (SELECT 1 FROM parts n WHERE n.study_id = p.study_id AND n.part = 0 AND n.done)) \
                 ORDER BY s.priority DESC, s.id ASC, p.part ASC \
                 LIMIT 1 FOR UPDATE OF p SKIP LOCKED"
            ));
            let Some(next) = sqlx::query(sql).fetch_optional(&mut *tx).await? else {
                tx.rollback().await?;
                return Ok(None);
            };
            let (study, part): (StudyId, i32) = (next.try_get("study_id")?, next.try_get("part")?);
            let attempts: i64 = sqlx::query_scalar(
                "UPDATE parts SET holder = $3, attempts = attempts + 1, \
                 lease_until = clock_timestamp() + make_interval(secs => $4) \
                 WHERE study_id = $1 AND part = $2 RETURNING attempts",
            )
            .bind(study)
            .bind(part)
            .bind(server)
            .bind(lease.as_secs_f64())
            .fetch_one(&mut *tx)
            .await?;
            let sigmas = if next.try_get::<bool, _>("needs_nominal")? {
                sqlx::query_scalar("SELECT sigmas FROM parts WHERE study_id = $1 AND part = 0")
                    .bind(study)
                    .fetch_one(&mut *tx)
                    .await?
            } else {
                None
            };
            let spec: Vec<u8> = next.try_get("spec")?;
            tx.commit().await?;
            Ok(Some(PartClaim { study, part: part as u32, attempt: attempts as u32, spec, sigmas }))
        })
    }

    fn renew_part(&self, id: StudyId, part: u32, attempt: u32, lease: Duration) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let done = sqlx::query(
                "UPDATE parts SET lease_until = clock_timestamp() + make_interval(secs => $4) \
                 WHERE study_id = $1 AND part = $2 AND attempts = $3 AND NOT done",
            )
            .bind(id)
            .bind(part as i32)
            .bind(i64::from(attempt))
            .bind(lease.as_secs_f64())
            .execute(&self.pool)
            .await?;
            fenced(id, done.rows_affected())
        })
    }

    fn put_part_window(&self, id: StudyId, part: u32, attempt: u32, index: u32, body: Vec<u8>) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let mut tx = self.pool.begin().await?;
            // The fenced update first: it locks the part's row, so a claim
            // that takes the part over, or the study's end, waits for this
            // window or fences it.
            let held = sqlx::query(
                "UPDATE parts SET attempts = attempts WHERE study_id = $1 AND part = $2 AND attempts = $3 AND NOT done",
            )
            .bind(id)
            .bind(part as i32)
            .bind(i64::from(attempt))
            .execute(&mut *tx)
            .await?;
            fenced(id, held.rows_affected())?;
            sqlx::query(
                "INSERT INTO part_windows (study_id, part, window_index, body) VALUES ($1, $2, $3, $4) \
                 ON CONFLICT DO NOTHING",
            )
            .bind(id)
            .bind(part as i32)
            .bind(index as i32)
            .bind(&body)
            .execute(&mut *tx)
            .await?;
            tx.commit().await?;
            Ok(())
        })
    }

    fn finish_part(&self, id: StudyId, part: u32, attempt: u32, sigmas: Option<Vec<u8>>) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let done = sqlx::query(
                "UPDATE parts SET done = TRUE, sigmas = $4, lease_until = NULL \
                 WHERE study_id = $1 AND part = $2 AND attempts = $3 AND NOT done",
            )
            .bind(id)
            .bind(part as i32)
            .bind(i64::from(attempt))
            .bind(sigmas)
            .execute(&self.pool)
            .await?;
            fenced(id, done.rows_affected())
        })
    }

    fn release_part(&self, id: StudyId, part: u32, attempt: u32) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let done = sqlx::query(
                "UPDATE parts SET holder = NULL, lease_until = NULL \
                 WHERE study_id = $1 AND part = $2 AND attempts = $3 AND NOT done",
            )
            .bind(id)
            .bind(part as i32)
            .bind(i64::from(attempt))
            .execute(&self.pool)
            .await?;
            fenced(id, done.rows_affected())
        })
    }

    fn put_check(&self, id: StudyId, fence: Fence, body: Vec<u8>) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let sql = sqlx::AssertSqlSafe(format!(
                "UPDATE studies SET last_check = $2 WHERE id = $1 AND {}",
                fence_condition("$3::BIGINT")
            ));
            let done = sqlx::query(sql).bind(id).bind(&body).bind(fence.code()).execute(&self.pool).await?;
            fenced(id, done.rows_affected())
        })
    }

    fn last_check(&self, id: StudyId) -> StoreFuture<'_, Option<Vec<u8>>> {
        Box::pin(async move {
            let found: Option<Option<Vec<u8>>> = sqlx::query_scalar("SELECT last_check FROM studies WHERE id = $1")
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
            Ok(found.flatten())
        })
    }

    fn part_windows_stored<'a>(&'a self, id: StudyId, index: u32, parts: &'a [u32]) -> StoreFuture<'a, u32> {
        Box::pin(async move {
            let n: i64 = sqlx::query_scalar(
                "SELECT count(*) FROM part_windows WHERE study_id = $1 AND window_index = $2 AND part = ANY($3)",
            )
            .bind(id)
            .bind(index as i32)
            .bind(parts.iter().map(|&p| p as i32).collect::<Vec<i32>>())
            .fetch_one(&self.pool)
            .await?;
            Ok(n as u32)
        })
    }

    fn part_windows<'a>(&'a self, id: StudyId, index: u32, parts: &'a [u32]) -> StoreFuture<'a, Vec<(u32, Vec<u8>)>> {
        Box::pin(async move {
            let rows = sqlx::query(
                "SELECT part, body FROM part_windows WHERE study_id = $1 AND window_index = $2 AND part = ANY($3) \
                 ORDER BY part",
            )
            .bind(id)
            .bind(index as i32)
            .bind(parts.iter().map(|&p| p as i32).collect::<Vec<i32>>())
            .fetch_all(&self.pool)
            .await?;
            rows.iter().map(|r| Ok((r.try_get::<i32, _>("part")? as u32, r.try_get("body")?))).collect()
        })
    }
}
