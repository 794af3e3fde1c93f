-- Several instances serve one game in turn (a load balancer may send each request of a game to
-- another instance), each with the game cached in memory. `next_seq` is the number of move
-- requests stored: an instance appends a request only if the game is still at the seq its
-- cache was at (a compare-and-set in the commit's own statement), so a stale cache is found out
-- by the write itself, reloaded from `moves`, and the request answered as one server would.
-- `health` holds one row per instance, rewritten by each readiness probe: a write the database
-- must commit.

ALTER TABLE games ADD COLUMN next_seq BIGINT NOT NULL DEFAULT 0;

UPDATE games SET next_seq = (SELECT COALESCE(MAX(seq) + 1, 0) FROM moves WHERE moves.game_id = games.id);

CREATE TABLE health (
    instance    TEXT PRIMARY KEY,
    checked_at  BIGINT NOT NULL     -- unix milliseconds of the last probe
);
