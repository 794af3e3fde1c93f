-- Tournament games no longer keep their game's move token: every hand-out issues a fresh one
-- (only its SHA-256 is stored, in `games`), so a leaked database holds no usable secret.
ALTER TABLE tournament_games DROP COLUMN game_token;

-- The server instance playing a game (house and webhook games) or the last one to hand it
-- out; kept after the game ends, so it is known which instance played what.
ALTER TABLE tournament_games ADD COLUMN claimed_by TEXT;
