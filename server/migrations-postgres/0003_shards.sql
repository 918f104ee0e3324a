-- One study split over the servers that share this database
-- (server/src/shards.rs): each part of its samples is claimed, leased and
-- fenced by attempt like a study, and its unreduced windows wait here for
-- the study's holder to merge them.
CREATE TABLE parts (
    study_id      BIGINT  NOT NULL REFERENCES studies (id) ON DELETE CASCADE,
    -- The index in the study's split (rmuq::engine::parts); 0 is the
    -- nominal part.
    part          INTEGER NOT NULL,
    -- A random-matrix part: it starts once part 0 has its dispersions.
    needs_nominal BOOLEAN NOT NULL,
    holder        TEXT,
    lease_until   TIMESTAMPTZ,
    attempts      BIGINT  NOT NULL DEFAULT 0,
    done          BOOLEAN NOT NULL DEFAULT FALSE,
    -- Part 0, once done: rmuq.v1.PartSigmas, the dispersions of every step.
    sigmas        BYTEA,
    PRIMARY KEY (study_id, part)
);

CREATE TABLE part_windows (
    study_id     BIGINT  NOT NULL,
    part         INTEGER NOT NULL,
    window_index INTEGER NOT NULL,
    -- rmuq.v1.PartWindow, encoded.
    body         BYTEA   NOT NULL,
    PRIMARY KEY (study_id, window_index, part),
    FOREIGN KEY (study_id, part) REFERENCES parts (study_id, part) ON DELETE CASCADE
);
-- Sample values do not compress: store them out of line without trying.
ALTER TABLE part_windows ALTER COLUMN body SET STORAGE EXTERNAL;
