-- One row per server process, rewritten by each readiness probe (`GET /readyz`): a write the
-- store must commit and sync, through the same writer as the moves.

CREATE TABLE health (
    instance    TEXT PRIMARY KEY,
    checked_at  INTEGER NOT NULL    -- unix milliseconds of the last probe
);
