// Everything the page asks the server, through its public API only (spec/protocol.md): the
// JSON calls, a game's replay, the move WebSocket, hunts, and the URLs of the server's
// pictures and files that the page links or shows. Holds no state.

/**
 * An API call: the JSON body, or an Error carrying the problem+json the server sent (and its
 * `Retry-After` header, if any, as `retryAfter`).
 */
async function api(path, options = {}) {
  const res = await fetch(path, options);
  const text = await res.text();
  let body = text;
  try { body = JSON.parse(text); } catch (_) { /* NDJSON or SVG */ }
  if (!res.ok) {
    const err = new Error(body && body.detail ? `${body.title}: ${body.detail}` : `HTTP ${res.status}`);
    err.problem = body;
    err.retryAfter = res.headers.get("retry-after");
    throw err;
  }
  return body;
}

/** The path of game `id` (the server's ids are plain hex, so encoding changes none of them). */
function gamePath(id) {
  return `/v1/games/${encodeURIComponent(id)}`;
}

/** The path of tournament `id`. */
function tournamentPath(id) {
  return `/v1/tournaments/${encodeURIComponent(id)}`;
}

/** The path of hunt `id`. */
function huntPath(id) {
  return `/v1/hunts/${encodeURIComponent(id)}`;
}

/** The adversaries the server offers, with their parameter schemas and defaults. */
export async function fetchAdversaries() {
  return (await api("/v1/adversaries")).adversaries;
}

/** A new game against `adversary`, played by the person at this page. */
export function createGame(adversary, params) {
  return api("/v1/games", {
    method: "POST", headers: { "content-type": "application/json" },
    body: JSON.stringify({ adversary, params, player: "browser" }),
  });
}

/** A house game: the server plays `strategy` itself on `adversary` with `params`. */
export function createHouseGame(adversary, params, strategy, seed) {
  return api("/v1/games", {
    method: "POST", headers: { "content-type": "application/json" },
    body: JSON.stringify({ adversary, params, house: strategy, seed, player: `workbench ${strategy}` }),
  });
}

/** The snapshot of game `id`: its status, sequence number and what is known of it. */
export function fetchGame(id) {
  return api(gamePath(id));
}

/** The certified result of the ended game `id`. */
export function fetchResult(id) {
  return api(`${gamePath(id)}/result`);
}

/** Waits until game `id` has ended and returns its result. */
export async function waitForResult(id) {
  for (;;) {
    const snap = await fetchGame(id);
    if (snap.status !== "running") return fetchResult(id);
    await new Promise((ok) => setTimeout(ok, 100));
  }
}

/**
 * A new hunt for `spec.strategy`'s worst polygon (`spec` as `POST /v1/hunts` takes it; keys
 * left undefined take the server's defaults): the hunt as the server started it.
 */
export function createHunt(spec) {
  return api("/v1/hunts", {
    method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(spec),
  });
}

/** Hunt `id` as it stands: its status, progress, best polygon so far and, once ended, its result. */
export function fetchHunt(id) {
  return api(huntPath(id));
}

/**
 * The replay of game `id` as NDJSON text (a header line, one line per move request, and the
 * result once ended); a refusal becomes an Error saying the problem's title and detail.
 */
export async function fetchReplayText(id) {
  const res = await fetch(`${gamePath(id)}/replay`);
  const text = await res.text();
  if (!res.ok) {
    const p = JSON.parse(text);
    throw new Error(`${p.title}: ${p.detail}`);
  }
  return text;
}

/**
 * The replay of game `id` through `api`: the NDJSON text, except that a replay of one line
 * (the header alone) is valid JSON, so it comes back parsed.
 */
export function fetchReplayBody(id) {
  return api(`${gamePath(id)}/replay`);
}

/** The move WebSocket of a game just created (`game` as the server returned it, with its token). */
export function openGameSocket(game) {
  return new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}${gamePath(game.id)}/ws?token=${encodeURIComponent(game.token)}`);
}

/**
 * The server's SVG picture of game `id`; with `seq`, as of that many requests, so that each
 * new state is a new URL and the image reloads.
 */
export function gamePictureUrl(id, seq) {
  const url = `${gamePath(id)}/picture.svg`;
  return seq === undefined ? url : `${url}?seq=${seq}`;
}

/** The tournaments the server knows. */
export async function fetchTournaments() {
  return (await api("/v1/tournaments")).tournaments;
}

/** The leaderboard of tournament `id`. */
export function fetchLeaderboard(id) {
  return api(`${tournamentPath(id)}/leaderboard`);
}

/** The leaderboard of tournament `id` as a CSV file, to link to. */
export function leaderboardCsvUrl(id) {
  return `${tournamentPath(id)}/leaderboard?format=csv`;
}

/** The server's SVG plot of tournament `id`: worst ratio against size. */
export function tournamentPlotUrl(id) {
  return `${tournamentPath(id)}/plot.svg`;
}
