-- A study run until precise: the last check point's findings
-- (rmuq.v1.PrecisionCheck), written by its holder as it runs, so that a
-- watcher on another server can show them (server/src/watch.rs).
ALTER TABLE studies ADD COLUMN last_check BYTEA;
