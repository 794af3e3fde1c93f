-- Tournaments, as in the SQLite schema (migrations/sqlite 0002 and 0003), in PostgreSQL types.
-- Several server instances share these tables: a game is claimed with
-- `SELECT ... FOR UPDATE SKIP LOCKED`, so each is played by one instance at a time.

CREATE TABLE tournaments (
    id          TEXT PRIMARY KEY,
    name        TEXT NOT NULL,
    spec        TEXT NOT NULL,      -- JSON: the validated spec, defaults filled in
    token_hash  BYTEA NOT NULL CHECK (octet_length(token_hash) = 32),
                                    -- SHA-256 of the organiser's token
    status      TEXT NOT NULL CHECK (status IN ('running', 'finished', 'cancelled')),
    games_total BIGINT NOT NULL,
    created_at  BIGINT NOT NULL     -- unix seconds
);

-- Entrants; pull entrants have a secret, stored hashed.
CREATE TABLE tournament_entrants (
    tournament_id TEXT NOT NULL REFERENCES tournaments(id),
    entrant       TEXT NOT NULL,    -- name@version
    kind          TEXT NOT NULL CHECK (kind IN ('house', 'pull', 'webhook')),
    token_hash    BYTEA CHECK (octet_length(token_hash) = 32),
    PRIMARY KEY (tournament_id, entrant)
);

-- The games of a tournament: one per entrant, cell and seed.
CREATE TABLE tournament_games (
    tournament_id TEXT NOT NULL REFERENCES tournaments(id),
    idx           BIGINT NOT NULL,  -- position in entrants x cells x seeds
    entrant       TEXT NOT NULL,
    kind          TEXT NOT NULL,    -- the entrant's kind
    cell          BIGINT NOT NULL,  -- index into the spec's cells
    seed          BIGINT NOT NULL,  -- u64 stored bit for bit as i64
    game_id       TEXT REFERENCES games(id), -- NULL until first played
    status        TEXT NOT NULL
                  CHECK (status IN ('pending', 'playing', 'finished', 'forfeit', 'cancelled')),
    claimed_at    BIGINT,           -- unix milliseconds of the hand-out or the last sign of life
    claimed_seq   BIGINT,           -- the game's move requests when last seen
    claimed_by    TEXT,             -- the server instance that claimed it last
    reason        TEXT,             -- why a forfeit
    PRIMARY KEY (tournament_id, idx)
);

CREATE INDEX tournament_games_open ON tournament_games(tournament_id, status);
CREATE INDEX tournaments_running ON tournaments(status) WHERE status = 'running';
