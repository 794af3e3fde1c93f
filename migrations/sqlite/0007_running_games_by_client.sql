-- The running games of each creating address, counted at every creation: the per-address
-- limit (--live-games-per-client) is the store's count, so that a game ended on any instance
-- (finished, resigned, abandoned) gives its place back on all of them.
CREATE INDEX games_running_by_client ON games (client) WHERE status = 'running';
