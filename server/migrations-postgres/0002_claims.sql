-- Several servers share this database and its queue
-- (server/src/store/claims.rs): a RUNNING study is held by one server
-- until its lease ends, and `attempts` fences the holder's writes.
ALTER TABLE studies
    -- The holding server's name, for operators (NULL while queued; once
    -- finished, the server that ran it).
    ADD COLUMN holder           TEXT,
    -- The database's clock, never a server's: servers whose clocks
    -- disagree still agree on whose lease has ended.
    ADD COLUMN lease_until      TIMESTAMPTZ,
    -- Set by a cancel on any server; the holder sees it when it renews.
    ADD COLUMN cancel_requested BOOLEAN NOT NULL DEFAULT FALSE,
    -- Samples x reported steps, for the per-owner work limit on every
    -- server (0 for studies queued before this column existed).
    ADD COLUMN sample_steps     BIGINT  NOT NULL DEFAULT 0;

-- Fair share across servers: the turn at which each owner last had a study
-- started, from one sequence, as the single-server scheduler counts turns.
CREATE TABLE owner_turns (
    owner TEXT   PRIMARY KEY,
    turn  BIGINT NOT NULL
);
CREATE SEQUENCE owner_turn;
