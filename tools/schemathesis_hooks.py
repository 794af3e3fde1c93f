"""schemathesis hooks for tools/schemathesis.sh (loaded through `hooks` in its config file).

They do only what the OpenAPI document itself promises and JSON Schema cannot say; none of
them accepts an answer or drops a failure (no `filter_failure`, no status lists):

1. A move request carries moves of its game's own family. The document's `MoveRequest` is
   one schema for all games (a string of N E S W for grid games, a list of commands for line
   and ray games), so a generated body is of the wrong family two times in three, and the
   server rightly refuses it with 400. The hooks remember every game the server created or
   handed out (its adversary, parameters and state, from the replies) and, for a positive
   move request on such a game, choose the moves from what the server showed: on a grid a
   walk over known free cells through the free cells not yet visited, nearest first (home
   when every one is), on a line or on rays the next excursion of a strategy that reaches the
   horizon. Games therefore run to their end and their Result is checked against the
   document.
2. A move request continues its game. schemathesis follows a link from a reply chosen at
   random among all earlier replies of the scenario, most of them superseded, so its `seq`
   (taken from that reply by the link) is one the game has already passed. When the request's
   `seq` is such an earlier value of the same game, it is raised to the game's current one:
   the protocol says a client sends the number of requests accepted so far. Any other `seq`
   (a generated one, a future one) is left as it is, and the server must refuse it (409).
3. A move request whose bearer token is the one the server issued for that game is marked as
   carrying explicit credentials, so schemathesis' `ignored_auth` check probes it for real
   (the same request without a token and with a wrong one must get 401) instead of counting
   the link's token as made up.
4. The WebSocket route. A positive request to it carries the WebSocket handshake headers
   (RFC 6455; the document declares them) even where schemathesis left one out, and a
   `101 Switching Protocols` reply closes
   its connection: requests/urllib3 would otherwise put the upgraded connection back into its
   pool and write the next HTTP request into the WebSocket.
5. Creation bodies keep the rules across fields that JSON Schema cannot state and that
   api/README.md lists (see `_repair_*`); schemathesis would otherwise count the server's
   correct 400 as a valid request refused.

Negative test cases (generated to break the schema) are never changed.
"""

from __future__ import annotations

import http.client
import json
import math
from collections import deque
from fractions import Fraction

import hypothesis.internal.conjecture.engine as hypothesis_engine
import schemathesis

# ---------------------------------------------------------------------------------------------
# 0. Room for long scenarios (about the run, not the document). Hypothesis gives one test case
# (a whole stateful scenario) 8 * 1024 units of random choices; a scenario of creation bodies
# and moves runs out after 100 to 170 steps and is cut short, far from the end of a game.
# Eight times as much lets scenarios run their `max-steps`. Private to Hypothesis, hence the
# pinned version and the check that it is still there.
assert isinstance(hypothesis_engine.BUFFER_SIZE, int), "hypothesis moved BUFFER_SIZE"
hypothesis_engine.BUFFER_SIZE = 64 * 1024

# ---------------------------------------------------------------------------------------------
# 4. A 101 reply hands its connection to another protocol: close it (RFC 9110, 15.2.2).
_check_close = http.client.HTTPResponse._check_close


def _check_close_after_upgrade(self: http.client.HTTPResponse) -> bool:
    if self.status == 101:
        return True
    return _check_close(self)


http.client.HTTPResponse._check_close = _check_close_after_upgrade  # type: ignore[method-assign]

# ---------------------------------------------------------------------------------------------
# What the server said about each game, from its replies (one worker: no locking needed).

GAMES: dict[str, dict] = {}
STEP = {"N": (0, 1), "E": (1, 0), "S": (0, -1), "W": (-1, 0)}


def _operation_id(context) -> str | None:
    operation = getattr(context, "operation", None)
    if operation is None:
        return None
    return operation.definition.raw.get("operationId")


def _is_positive(case) -> bool:
    meta = getattr(case, "meta", None)
    if meta is None:
        return True
    return meta.generation.mode.is_positive


def _json(response):
    # Not `response.json()`: it caches the parsed body on the response, and schemathesis then
    # validates that cache even for a media type it does not read as JSON (the NDJSON replay).
    content_type = (response.headers.get("content-type") or [""])[0].split(";")[0].strip()
    if content_type not in ("application/json", "application/problem+json"):
        return None
    try:
        return json.loads(response.content)
    except ValueError:
        return None


def _learn_game(game: dict) -> None:
    """A creation reply or a handed-out tournament game: a game this run may play."""
    gid, adversary = game.get("id"), game.get("adversary")
    if not isinstance(gid, str) or not isinstance(adversary, str) or not game.get("token"):
        # No token: a house game, which the server plays itself.
        return
    state = {
        "family": adversary.split("/", 1)[0],
        "adversary": adversary,
        "params": game.get("params") or {},
        "token": game.get("token"),
        "seq": game.get("seq", 0),
        "seqs": {game.get("seq", 0)},
        "status": game.get("status", "running"),
        # grid
        "position": (0, 0),
        "free": set(),
        "blocked": set(),
        "visited": set(),
        # line and rays: the next command of the plan
        "command": 0,
    }
    old = GAMES.get(gid)
    if old is not None and old.get("seq", 0) > state["seq"]:
        old["token"] = state["token"]
        return
    if old is not None:
        # A game handed out again (tournament): same game, fresh token, everything seen so far.
        state["command"] = old["command"]
        state["visited"] = old["visited"]
    GAMES[gid] = state
    _observe(state, game.get("observation"))


def _observe(state: dict, observation) -> None:
    if not isinstance(observation, dict):
        return
    if state["family"] == "grid":
        position = observation.get("position")
        if isinstance(position, list) and len(position) == 2:
            state["position"] = tuple(position)
            state["visited"].add(tuple(position))
        for reveal in observation.get("revealed") or []:
            cell = reveal.get("cell") if isinstance(reveal, dict) else None
            if isinstance(cell, list) and len(cell) == 2:
                (state["free"] if reveal.get("free") else state["blocked"]).add(tuple(cell))
    else:
        commands = observation.get("commands")
        if isinstance(commands, int):
            state["command"] = max(state["command"], commands)


def _learn_move_reply(gid: str, sent: dict, body: dict) -> None:
    state = GAMES.get(gid)
    if state is None:
        return
    seq = body.get("seq")
    if isinstance(seq, int) and seq >= state["seq"]:
        if state["family"] == "grid" and seq > state["seq"]:
            # The path actually walked: every applied letter visited a cell.
            moves = sent.get("moves") if isinstance(sent, dict) else None
            applied = body.get("applied")
            if isinstance(moves, str) and isinstance(applied, int):
                x, y = state["position"]
                for letter in moves[:applied]:
                    dx, dy = STEP.get(letter, (0, 0))
                    x, y = x + dx, y + dy
                    state["visited"].add((x, y))
        state["seq"] = seq
        state["seqs"].add(seq)
        _observe(state, body.get("observation"))
    status = body.get("status") if isinstance(body.get("status"), str) else body.get("game_status")
    if status in ("running", "finished", "truncated"):
        state["status"] = status


def _learn_snapshot(gid: str, body: dict) -> None:
    state = GAMES.get(gid)
    if state is None:
        return
    seq = body.get("seq")
    if not isinstance(seq, int) or seq < state["seq"]:
        return
    state["seq"] = seq
    state["seqs"].add(seq)
    if isinstance(body.get("status"), str):
        state["status"] = body["status"]
    if state["family"] == "grid":
        for reveal in body.get("known") or []:
            cell = reveal.get("cell") if isinstance(reveal, dict) else None
            if isinstance(cell, list) and len(cell) == 2:
                (state["free"] if reveal.get("free") else state["blocked"]).add(tuple(cell))
        for cell in body.get("visited") or []:
            if isinstance(cell, list) and len(cell) == 2:
                state["visited"].add(tuple(cell))
        position = body.get("position")
        if isinstance(position, list) and len(position) == 2:
            state["position"] = tuple(position)


# Tournament id -> the secrets its creation reply gave: the organiser's token and the entrants'.
TOURNAMENTS: dict[str, dict] = {}


# DEPENDS ON THE NEW DOCUMENT: the operation ids and the reply shapes read here (CreatedGame,
# HandedOutGame in NextGame, CreatedTournament's `token` and `entrant_tokens`, MoveReplyBody and
# IllegalMoveFields with `seq`, `applied`, `status` / `game_status`, `observation`, the 409's
# `expected_seq`, GameSnapshot's `known`, `visited`, `position`).
@schemathesis.hook
def after_call(context, case, response) -> None:
    operation_id = _operation_id(context)
    body = _json(response)
    if not isinstance(body, dict):
        return
    gid = (case.path_parameters or {}).get("id")
    if operation_id == "create_game" and response.status_code == 201:
        _learn_game(body)
    elif operation_id == "create_tournament" and response.status_code == 201:
        if isinstance(body.get("id"), str):
            entrant_tokens = body.get("entrant_tokens")
            TOURNAMENTS[body["id"]] = {
                "token": body.get("token"),
                "entrant_tokens": set(entrant_tokens.values()) if isinstance(entrant_tokens, dict) else set(),
            }
    elif operation_id == "next_game" and response.status_code == 200:
        if isinstance(body.get("game"), dict):
            _learn_game(body["game"])
    elif operation_id == "post_moves" and isinstance(gid, str):
        if response.status_code in (200, 422):
            _learn_move_reply(gid, case.body, body)
        elif response.status_code == 409 and isinstance(body.get("expected_seq"), int):
            state = GAMES.get(gid)
            if state is not None and body["expected_seq"] > state["seq"]:
                _learn_snapshot(gid, {"seq": body["expected_seq"]})
        elif response.status_code == 410 and gid in GAMES:
            GAMES[gid]["status"] = "finished"
    elif operation_id == "get_game" and response.status_code == 200 and isinstance(gid, str):
        _learn_snapshot(gid, body)


# ---------------------------------------------------------------------------------------------
# 1. Moves of the game's own family.


def _path(start, goals, free) -> list[str] | None:
    """The shortest path over `free` from `start` to the nearest cell of `goals`."""
    came = {start: None}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        if cell in goals:
            path = []
            while came[cell] is not None:
                previous, letter = came[cell]
                path.append(letter)
                cell = previous
            return path[::-1]
        for letter, (dx, dy) in STEP.items():
            nxt = (cell[0] + dx, cell[1] + dy)
            if nxt in free and nxt not in came:
                came[nxt] = (cell, letter)
                queue.append(nxt)
    return None


def _grid_moves(state: dict) -> str | None:
    """Over known free cells only: from one unvisited free cell to the nearest next one, as far
    as 4096 letters go; home to the start once every known free cell is visited."""
    position = state["position"]
    free = state["free"] | state["visited"] | {(0, 0)}
    unvisited = set(free - state["visited"])
    letters: list[str] = []
    while unvisited and len(letters) < 4096:
        path = _path(position, unvisited, free)
        if path is None:
            break
        for letter in path:
            dx, dy = STEP[letter]
            position = (position[0] + dx, position[1] + dy)
            unvisited.discard(position)
        letters += path
    if not letters and position != (0, 0):
        letters = _path(position, {(0, 0)}, free) or []
    if not letters:
        # Nothing known to explore and already home: the game should have ended; one step to a
        # known free neighbour is still a legal move of the game's family.
        letters = [
            letter
            for letter, (dx, dy) in STEP.items()
            if (position[0] + dx, position[1] + dy) in free
        ][:1] or ["N"]
    return "".join(letters[:4096])


def _number(value, default: Fraction) -> Fraction:
    try:
        return Fraction(str(value))
    except (ValueError, ZeroDivisionError):
        return default


def _growth(state: dict) -> int:
    """An integer factor for excursions that always reach past the last frontier (with the
    game's execution errors) and reach the horizon within a few requests."""
    params = state["params"]
    delta = _number(params.get("delta", 0), Fraction(0))
    model = params.get("model", "none")
    if delta <= 0 or model in (None, "none"):
        base = Fraction(2)
    elif model == "multiplicative":
        base = 2 * (1 + delta) ** 2
    else:
        base = 2 * (1 + delta) / (1 - delta) if delta < 1 else Fraction(10**6)
    horizon = _number(params.get("horizon", 2**20), Fraction(2**20))
    fast = math.ceil(float(max(horizon, 1)) ** (1 / 6)) if horizon < 10**300 else 10**9
    return min(max(3, math.ceil(base) + 1, fast), 10**9)


# Numbers in a request have at most 64 digits (spec/protocol.md, Limits).
LONGEST = 10**59


def _line_moves(state: dict) -> list | None:
    """Turn points c^i on alternating sides, one excursion per request (so the reply of the
    command that ends the game carries its result)."""
    c = _growth(state)
    i = min(state["command"], 200)
    length = 1 if i == 0 else min(c ** (i - 1) + c**i, LONGEST)
    return [{"dir": "+" if state["command"] % 2 == 0 else "-", "length": str(length)}]


def _rays_moves(state: dict) -> list | None:
    """Cyclic excursions of depth c^(i // m) on ray i mod m, one per request."""
    m = _integer(state["params"].get("rays", 3)) or 3
    c = _growth(state)
    i = state["command"]
    depth = min(c ** min(i // m, 200), LONGEST)
    return [{"ray": i % m, "depth": str(depth)}]


def _moves_for(state: dict):
    family = state["family"]
    if family == "grid":
        return _grid_moves(state)
    if family == "line":
        return _line_moves(state)
    if family == "rays":
        return _rays_moves(state)
    return None


@schemathesis.hook
def before_call(context, case, kwargs) -> None:
    operation_id = _operation_id(context)
    if operation_id == "post_moves":
        _prepare_move(case)
    elif operation_id == "game_socket":
        _prepare_handshake(case)
    elif operation_id == "create_game":
        _repair_create_game(case)
    elif operation_id == "create_tournament":
        _repair_create_tournament(case)
    elif operation_id == "create_hunt":
        _repair_create_hunt(case)
    elif operation_id in ("cancel_tournament", "next_game"):
        tournament = TOURNAMENTS.get((case.path_parameters or {}).get("id"))
        if tournament is not None:
            key = "token" if operation_id == "cancel_tournament" else "entrant_tokens"
            issued = tournament[key] if key == "entrant_tokens" else {tournament["token"]}
            _mark_issued_credential(case, issued - {None})


def _bearer(case) -> str | None:
    for name, value in (case.headers or {}).items():
        if name.lower() == "authorization" and isinstance(value, str) and value.startswith("Bearer "):
            return value[len("Bearer ") :]
    return None


def _mark_issued_credential(case, issued) -> None:
    """3. A token the server itself issued for this resource is a real credential."""
    token = _bearer(case)
    if token is not None and token in issued:
        case._has_explicit_auth = True


def _prepare_move(case) -> None:
    gid = (case.path_parameters or {}).get("id")
    state = GAMES.get(gid) if isinstance(gid, str) else None
    if state is None:
        return
    _mark_issued_credential(case, {state.get("token")} - {None})
    if not _is_positive(case) or state["status"] != "running" or not isinstance(case.body, dict):
        return
    # 2. An earlier `seq` of this very game (a superseded reply the link read) -> the current one.
    seq = case.body.get("seq")
    if isinstance(seq, int) and seq in state["seqs"] and seq < state["seq"]:
        case.body["seq"] = state["seq"]
    # 1. Moves of the game's own family.
    moves = _moves_for(state)
    if moves is not None:
        case.body["moves"] = moves


def _prepare_handshake(case) -> None:
    if not _is_positive(case):
        return
    headers = case.headers if case.headers is not None else {}
    defaults = {
        "Connection": "Upgrade",
        "Upgrade": "websocket",
        "Sec-WebSocket-Version": "13",
        # Any 16 bytes in base64 (the RFC's own example): the same every run, so that a seed
        # reproduces the requests exactly.
        "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
    }
    for name, value in defaults.items():
        if not any(existing.lower() == name.lower() for existing in headers):
            headers[name] = value
    case.headers = headers


# ---------------------------------------------------------------------------------------------
# 5. Rules across fields of a creation body (api/README.md lists them). DEPENDS ON THE NEW
# DOCUMENT: each rule here must be one the document names as beyond JSON Schema.


# The house strategies of each family (spec/protocol.md, House games), by name; whether a
# parametrised one (`geometric:<f>`, `cyclic:<f>`, ...) fits the parameters is not the family
# rule and is left to the server.
HOUSE_FAMILY = {
    "dfs": "grid", "smartdfs": "grid", "cellexplore": "grid", "greedy": "grid", "random": "grid",
    "doubling": "line", "aware": "line", "optimal": "line", "geometric": "line", "iterations": "line",
    "cyclic": "rays",
}
HOUSE_DEFAULT = {"grid": "dfs", "line": "doubling", "rays": "cyclic"}


def _house_family(strategy) -> str | None:
    return HOUSE_FAMILY.get(strategy.split(":", 1)[0]) if isinstance(strategy, str) else None


def _integer(value) -> int | None:
    """An integer as JSON has it: `3` or `3.0` (schemathesis writes integers both ways)."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return None


def _family(adversary) -> str | None:
    return adversary.split("/", 1)[0] if isinstance(adversary, str) else None


def _repair_params(body: dict) -> None:
    adversary = body.get("adversary")
    params = body.get("params")
    if not isinstance(params, dict):
        return
    if adversary == "grid/random@1":
        # At most one hole per 20 cells.
        cells, holes = _integer(params.get("cells", 200)), _integer(params.get("holes"))  # 200: the default
        if cells is not None and holes is not None and holes > cells // 20:
            params["holes"] = cells // 20
    elif adversary == "grid/map@1":
        if "map" in params and "rows" in params:
            # Exactly one of `map` and `rows`.
            del params["rows"]
        rows = params.get("rows")
        if isinstance(rows, list) and rows and all(isinstance(row, str) for row in rows):
            params["rows"] = _repair_rows(rows)
        if "start" in params:
            # A start only with `map`, on a free cell of it, which only the map knows.
            del params["start"]
    elif adversary == "line/door@1":
        # `delta` is 0 exactly when `model` is `none` (the default), in (0, 1) otherwise.
        delta = _number(params.get("delta", 0), Fraction(-1))
        if params.get("model", "none") == "none":
            if delta != 0:
                params["delta"] = "0"
        elif not 0 < delta < 1:
            params["delta"] = "1/10"
    elif adversary == "rays/star@1":
        # `rays`, `model`, `delta` and `horizon` form a row of the tau table: model none with
        # delta 0, or symmetric / multiplicative with delta 1/10 or 1/5; horizon 2^8, 2^10,
        # 2^12 or 2^16 (any m), or 2^20 (m <= 3). Defaults: m = 3, none, 0, 2^20.
        rays = _integer(params.get("rays", 3))
        delta = _number(params.get("delta", 0), Fraction(-1))
        if params.get("model", "none") == "none":
            if delta != 0:
                params["delta"] = "0"
        elif delta not in (Fraction(1, 10), Fraction(1, 5)):
            params["delta"] = "1/10"
        horizon = _number(params.get("horizon", 2**20), Fraction(0))
        allowed = {2**8, 2**10, 2**12, 2**16} | ({2**20} if rays is not None and rays <= 3 else set())
        if horizon not in allowed:
            params["horizon"] = 2**16


def _repair_rows(rows: list[str]) -> list[str]:
    """Rows of one length, `.` `#` `S` only, exactly one `S`."""
    width = max(1, max(len(row) for row in rows))
    fixed = [(row + "#" * width)[:width] for row in rows]
    fixed = ["".join(ch if ch in ".#S" else "#" for ch in row) for row in fixed]
    seen = False
    out = []
    for row in fixed:
        chars = list(row)
        for i, ch in enumerate(chars):
            if ch == "S":
                if seen:
                    chars[i] = "."
                seen = True
        out.append("".join(chars))
    if not seen:
        out[0] = "S" + out[0][1:]
    return out


def _repair_create_game(case) -> None:
    if not _is_positive(case) or not isinstance(case.body, dict):
        return
    body = case.body
    _repair_params(body)
    # (A house strategy of the adversary's family: each adversary's schema has its own pattern.)
    if "pace_ms" in body and body.get("house") is None:
        # `pace_ms` only with `house`.
        del body["pace_ms"]
    house = body.get("house")
    params = body.get("params")
    model = params.get("model", "none") if isinstance(params, dict) else "none"
    if isinstance(house, str) and house.startswith("geometric:") and model != "none":
        # `geometric:<f>` only for a line game without errors.
        body["house"] = "doubling"


def _repair_create_hunt(case) -> None:
    """The exact hunt searches a box of 2 to 49 cells (api/README.md)."""
    if not _is_positive(case) or not isinstance(case.body, dict):
        return
    body = case.body
    if body.get("method") != "exact":
        return
    box = body.get("box")
    if not isinstance(box, dict) or not 2 <= box.get("rows", 0) * box.get("cols", 0) <= 49:
        body["box"] = {"rows": 3, "cols": 3}


def _repair_create_tournament(case) -> None:
    if not _is_positive(case) or not isinstance(case.body, dict):
        return
    body = case.body
    entrants = body.get("entrants")
    cells = body.get("cells")
    if not isinstance(entrants, list) or not isinstance(cells, list):
        return
    # An entrant's `name@version` once.
    seen = set()
    for index, entrant in enumerate(entrants):
        if not isinstance(entrant, dict):
            continue
        if (entrant.get("name"), entrant.get("version")) in seen and isinstance(entrant.get("name"), str):
            entrant["name"] = f"{entrant['name'][:90]}~{index}"
        seen.add((entrant.get("name"), entrant.get("version")))
    for cell in cells:
        if isinstance(cell, dict):
            _repair_params(cell)
    # A house entrant's strategy fit for every cell: cells of one family when there is one.
    houses = [e for e in entrants if isinstance(e, dict) and e.get("kind") == "house"]
    families = [_family(cell.get("adversary")) for cell in cells if isinstance(cell, dict)]
    if houses and families:
        family = families[0]
        body["cells"] = cells = [c for c, f in zip(cells, families) if f == family] or cells[:1]
        for entrant in houses:
            if family in HOUSE_DEFAULT and _house_family(entrant.get("strategy")) != family:
                entrant["strategy"] = HOUSE_DEFAULT[family]
        # `geometric:<f>` only where no cell is a line game with errors.
        with_errors = any(
            isinstance(c, dict) and isinstance(c.get("params"), dict)
            and c["params"].get("model", "none") != "none"
            for c in body["cells"]
        )
        for entrant in houses:
            strategy = entrant.get("strategy")
            if with_errors and isinstance(strategy, str) and strategy.startswith("geometric:"):
                entrant["strategy"] = "doubling"
    # At most 10000 games: entrants x cells x seeds.
    seeds = body.get("seeds")
    count = len(entrants) * len(cells)
    if isinstance(seeds, list) and count * len(seeds) > 10000:
        body["seeds"] = seeds[: max(1, 10000 // max(1, count))]
