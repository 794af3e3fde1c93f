-- Hunts (POST /v1/hunts): the search for the polygon on which a bundled strategy does worst.
-- `spec` is the request with its defaults filled (JSON), `state` the progress, the best
-- polygon so far and the result (JSON). The instance running a hunt renews `renewed_at`
-- with every progress write; a running hunt whose instance stopped goes stale and is run
-- again by another (a hunt is determined by its spec, so it finds the same polygon).
CREATE TABLE hunts (
    id          TEXT PRIMARY KEY,
    spec        TEXT NOT NULL,
    status      TEXT NOT NULL CHECK (status IN ('running', 'finished', 'stopped', 'failed')),
    state       TEXT NOT NULL,
    instance    TEXT NOT NULL,
    renewed_at  INTEGER NOT NULL,
    created_at  INTEGER NOT NULL,
    client      TEXT
);
CREATE INDEX hunts_running ON hunts (renewed_at) WHERE status = 'running';
