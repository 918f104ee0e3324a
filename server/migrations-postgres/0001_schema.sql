-- The PostgreSQL schema: the same tables as the SQLite one
-- (server/migrations/), in PostgreSQL's types. Times are nanoseconds since
-- the Unix epoch, as there.
CREATE TABLE studies (
    id          BIGINT  GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    owner       TEXT    NOT NULL,
    state       INTEGER NOT NULL,
    priority    INTEGER NOT NULL,
    -- Empty when the request had none; unique per owner otherwise (AIP-155).
    request_id  TEXT    NOT NULL,
    -- The rmuq.v1.Study as submitted, canonically encoded.
    spec        BYTEA   NOT NULL,
    create_time BIGINT  NOT NULL,
    start_time  BIGINT,
    end_time    BIGINT,
    steps_done  BIGINT  NOT NULL DEFAULT 0,
    total_steps BIGINT  NOT NULL,
    attempts    BIGINT  NOT NULL DEFAULT 0,
    -- google.rpc.Status, encoded, for FAILED and CANCELLED.
    error       BYTEA,
    -- rmuq.v1.Summary, encoded, for SUCCEEDED.
    summary     BYTEA
);

CREATE UNIQUE INDEX studies_owner_request_id ON studies (owner, request_id) WHERE request_id <> '';
CREATE INDEX studies_state ON studies (state);
CREATE INDEX studies_owner ON studies (owner);

-- Per-step statistics, one row per engine window ([first_step, end_step)).
CREATE TABLE windows (
    study_id   BIGINT NOT NULL REFERENCES studies (id) ON DELETE CASCADE,
    first_step BIGINT NOT NULL,
    end_step   BIGINT NOT NULL,
    -- rmuq.v1.Window, encoded.
    body       BYTEA  NOT NULL,
    PRIMARY KEY (study_id, first_step)
);

-- Bearer tokens of TCP clients: only the SHA-256 of a token is kept.
CREATE TABLE tokens (
    id          BIGINT  GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    hash        BYTEA   NOT NULL UNIQUE,
    owner       TEXT    NOT NULL,
    admin       BOOLEAN NOT NULL DEFAULT FALSE,
    create_time BIGINT  NOT NULL,
    revoke_time BIGINT
);

-- Written to by the store's probe and rolled back: a table of its own, so
-- that probing does not consume study ids (a sequence is not transactional).
CREATE TABLE probes (
    body BYTEA NOT NULL
);
