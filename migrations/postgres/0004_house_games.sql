-- House games (the server plays them with a bundled strategy) outlive the instance playing
-- them: the strategy and pace are stored with the game, and the instance playing it holds a
-- lease it renews. A lease not renewed in time (its instance stopped) lets any instance take
-- the game over and continue it from its stored moves.

ALTER TABLE games ADD COLUMN house TEXT;                              -- JSON {"strategy", "pace_ms"}; NULL: a client plays
ALTER TABLE games ADD COLUMN house_instance TEXT;                     -- the instance playing it
ALTER TABLE games ADD COLUMN house_renewed_at BIGINT NOT NULL DEFAULT 0;   -- unix ms of its last renewal

CREATE INDEX games_house_running ON games(house_renewed_at)
    WHERE house IS NOT NULL AND status = 'running';
