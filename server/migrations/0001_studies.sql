-- The queue and the results of studies. Every table is keyed by study id;
-- a study's windows are deleted with it.
CREATE TABLE studies (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    owner       TEXT    NOT NULL,
    state       INTEGER NOT NULL,
    priority    INTEGER NOT NULL,
    -- Empty when the request had none; unique otherwise (AIP-155).
    request_id  TEXT    NOT NULL,
    -- The rmuq.v1.Study as submitted, canonically encoded.
    spec        BLOB    NOT NULL,
    create_time INTEGER NOT NULL,
    start_time  INTEGER,
    end_time    INTEGER,
    steps_done  INTEGER NOT NULL DEFAULT 0,
    total_steps INTEGER NOT NULL,
    attempts    INTEGER NOT NULL DEFAULT 0,
    -- google.rpc.Status, encoded, for FAILED and CANCELLED.
    error       BLOB,
    -- rmuq.v1.Summary, encoded, for SUCCEEDED.
    summary     BLOB
);

CREATE UNIQUE INDEX studies_request_id ON studies (request_id) WHERE request_id <> '';
CREATE INDEX studies_state ON studies (state);
CREATE INDEX studies_owner ON studies (owner);

-- Per-step statistics, one row per engine window ([first_step, end_step)).
CREATE TABLE windows (
    study_id   INTEGER NOT NULL REFERENCES studies (id) ON DELETE CASCADE,
    first_step INTEGER NOT NULL,
    end_step   INTEGER NOT NULL,
    -- rmuq.v1.Window, encoded.
    body       BLOB    NOT NULL,
    PRIMARY KEY (study_id, first_step)
) WITHOUT ROWID;
