-- Bearer tokens of TCP clients. Only the SHA-256 of a token is kept, so a
-- copy of the database lets no one call the server; a revoked token stays
-- listed (with its revoke_time) so that the log of who could call stays whole.
CREATE TABLE tokens (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    -- SHA-256 of the token's text, 32 bytes.
    hash        BLOB    NOT NULL UNIQUE,
    owner       TEXT    NOT NULL,
    admin       INTEGER NOT NULL DEFAULT 0,
    create_time INTEGER NOT NULL,
    revoke_time INTEGER
);
