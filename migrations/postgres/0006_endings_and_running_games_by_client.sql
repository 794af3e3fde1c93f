-- A game also ends resigned (its player gave up) or abandoned (nobody moved it for the idle
-- timeout): the status check of 0001 knew only running, finished and truncated, so those
-- endings were refused on PostgreSQL.
ALTER TABLE games DROP CONSTRAINT games_status_check;
ALTER TABLE games ADD CONSTRAINT games_status_check
    CHECK (status IN ('running', 'finished', 'truncated', 'resigned', 'abandoned'));

-- The running games of each creating address, counted at every creation: the per-address
-- limit (--live-games-per-client) is the store's count, so that a game ended on any instance
-- (finished, resigned, abandoned) gives its place back on all of them.
CREATE INDEX games_running_by_client ON games (client) WHERE status = 'running';
