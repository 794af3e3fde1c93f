"""A client for the lowerbound game server (protocol v1), standard library only.

    from lowerbound import Game, ProblemError

    game = Game.create("http://127.0.0.1:8080", "grid/corridor-2@1", {"q": 8})
    reply = game.move("E")          # a grid move string, or a list of line commands
    print(reply["observation"])
    ...
    print(game.result()["ratio"])

`Game.resume(server, id, token)` picks a game up again after a crash: the snapshot says where
the robot stands and which `seq` the server expects next.

Every refusal of the server (an RFC 9457 problem) is raised as `ProblemError` with its
`status`, `code` and `detail`; `IllegalMove` is the one for `illegal_move`, after which the
game goes on from the moves that were applied. A server that cannot be reached even after
retrying raises `ServerUnreachable`.

This module imports nothing outside the standard library and nothing else of its package
(the WebSocket transport is loaded only when asked for), so it can be copied next to a bot as
`lowerbound.py`.
"""

from __future__ import annotations

import email.utils
import http.client
import importlib
import json
import time
import urllib.error
import urllib.parse
import urllib.request
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Protocol, Sequence, TypeVar, Union

__all__ = [
    "Game",
    "ProblemError",
    "IllegalMove",
    "ServerUnreachable",
    "Transport",
    "JsonObject",
    "Moves",
    "RETRIES",
    "TIMEOUT_SECONDS",
]

__version__ = "1.0.0"

#: A decoded JSON object, as the server sends them (observations, replies, results).
JsonObject = Dict[str, Any]
#: What a move request carries: a string over N E S W (grid games) or a list of command
#: objects (line and rays games, see `spec/line.md`).
Moves = Union[str, Sequence[Mapping[str, Any]]]

#: Transient failures are retried this many times, waiting a little longer each time.
RETRIES = 5
#: The first wait between two attempts, in seconds; it doubles after every attempt.
BACKOFF_SECONDS = 0.2
#: The longest wait a `Retry-After` header can impose, in seconds.
MAX_RETRY_AFTER_SECONDS = 60.0
#: How long one request may take, in seconds.
TIMEOUT_SECONDS = 30.0

_USER_AGENT = f"lowerbound-python/{__version__}"
_T = TypeVar("_T")


class ProblemError(Exception):
    """The server refused a request: an `application/problem+json` answer.

    `status` is the HTTP status, `problem` the whole problem document, `code` its stable
    code (`seq_mismatch`, `validation_failed`, ...), `detail` the human explanation and
    `retry_after` the seconds the server asked to wait (429 and 503), if it said."""

    def __init__(self, status: int, problem: Any, retry_after: Optional[float] = None) -> None:
        self.status: int = status
        self.problem: JsonObject = problem if isinstance(problem, dict) else {"detail": str(problem)}
        self.code: str = str(self.problem.get("code", "unknown"))
        self.detail: str = str(self.problem.get("detail", ""))
        self.retry_after: Optional[float] = retry_after
        super().__init__(f"{status} {self.code}: {self.detail}")

    @classmethod
    def of(cls, status: int, problem: Any, retry_after: Optional[float] = None) -> ProblemError:
        """The right exception for a problem: `IllegalMove` for `illegal_move`, else
        `ProblemError`."""
        if isinstance(problem, dict) and problem.get("code") == "illegal_move":
            return IllegalMove(status, problem, retry_after)
        return ProblemError(status, problem, retry_after)


class IllegalMove(ProblemError):
    """A move was illegal. `applied` moves of the batch were applied, `index` is the bad one,
    `observation` is what the robot sees after the applied prefix."""

    @property
    def applied(self) -> int:
        """How many moves of the batch were applied before the illegal one."""
        return int(self.problem.get("applied", 0))

    @property
    def index(self) -> Optional[int]:
        """The index of the illegal move in the batch."""
        index = self.problem.get("index")
        return None if index is None else int(index)

    @property
    def reason(self) -> Optional[str]:
        """Why the move is illegal (e.g. `blocked`)."""
        reason = self.problem.get("reason")
        return None if reason is None else str(reason)

    @property
    def observation(self) -> Optional[JsonObject]:
        """The observation after the applied prefix (what was revealed by it)."""
        observation = self.problem.get("observation")
        return observation if isinstance(observation, dict) else None


class ServerUnreachable(Exception):
    """The server could not be reached, even after retrying."""


class Transport(Protocol):
    """Another way to send move requests than one HTTP request each (see
    `Game.use_websocket`). `send` takes the request body `{"seq": k, "moves": M}` and
    returns the move reply, or raises `ProblemError` (`IllegalMove`) or `ServerUnreachable`
    exactly as the HTTP transport does."""

    def send(self, body: JsonObject) -> JsonObject:
        """Sends one move request and returns its reply."""
        ...

    def close(self) -> None:
        """Releases the connection."""
        ...


def parse_retry_after(value: Optional[str], now: Optional[float] = None) -> Optional[float]:
    """The seconds a `Retry-After` header asks for: delta-seconds or an HTTP date; None when
    absent or unreadable."""
    if value is None:
        return None
    value = value.strip()
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError, IndexError):
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=timezone.utc)
    current = datetime.now(timezone.utc).timestamp() if now is None else now
    return max(0.0, when.timestamp() - current)


def _fetch(method: str, url: str, body: Optional[Any] = None, token: Optional[str] = None,
           accept: str = "application/json") -> bytes:
    """One HTTP request; returns the body of a 2xx answer. Raises ProblemError for a 4xx/5xx
    answer and URLError, OSError or HTTPException when the server cannot be reached."""
    data = None if body is None else json.dumps(body).encode("utf-8")
    headers = {"Accept": accept, "User-Agent": _USER_AGENT}
    if data is not None:
        headers["Content-Type"] = "application/json"
    if token is not None:
        headers["Authorization"] = "Bearer " + token
    req = urllib.request.Request(url, data=data, method=method, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=TIMEOUT_SECONDS) as res:
            payload: bytes = res.read()
            return payload
    except urllib.error.HTTPError as e:
        raw = e.read().decode("utf-8", "replace")
        try:
            problem: Any = json.loads(raw)
        except ValueError:
            problem = {"detail": raw}
        retry_after = parse_retry_after(e.headers.get("Retry-After") if e.headers else None)
        if retry_after is None and isinstance(problem, dict):
            seconds = problem.get("retry_after")
            if isinstance(seconds, (int, float)):
                retry_after = float(seconds)
        raise ProblemError.of(e.code, problem, retry_after) from None


def _with_retries(what: str, attempt: Callable[[], _T]) -> _T:
    """Runs `attempt` again for what the protocol calls transient: the server unreachable
    (connection refused or reset, timeout), `429` (`rate_limited`, `too_many_games`) and
    `503 store_unavailable`, waiting at least as long as `Retry-After` says."""
    delay = BACKOFF_SECONDS
    for n in range(RETRIES + 1):
        last = n == RETRIES
        try:
            return attempt()
        except ProblemError as e:
            if e.status not in (429, 503) or last:
                raise
            wait = delay if e.retry_after is None else max(delay, e.retry_after)
            time.sleep(min(wait, MAX_RETRY_AFTER_SECONDS))
        except (urllib.error.URLError, OSError, http.client.HTTPException) as e:
            if last:
                raise ServerUnreachable(f"{what}: {e}") from None
            time.sleep(delay)
        delay *= 2
    raise AssertionError("unreachable")


def _call(method: str, url: str, body: Optional[Any] = None, token: Optional[str] = None) -> Any:
    """A JSON request with retries (see `_with_retries`). Retrying a move is safe: the server
    answers a repeated request (same `seq`, same body) with the reply it gave the first time
    and changes nothing."""
    raw = _with_retries(f"{method} {url}", lambda: _fetch(method, url, body, token))
    return json.loads(raw.decode("utf-8"))


class Game:
    """One game on a server: create it or resume it, then move until it ends.

    Attributes: `server` (base URL), `id`, `token` (the secret that moves need), `seq` (the
    number of move requests the server has accepted; the next move sends it), `status`
    (`running`, `finished` or `truncated`), `adversary`, `params`, `observation` (the last
    observation: what the last request revealed) and `last_reply` (the server's last reply
    to a create or move request)."""

    def __init__(self, server: str, game_id: str, token: str, seq: int = 0,
                 status: str = "running", adversary: Optional[str] = None,
                 params: Optional[JsonObject] = None,
                 observation: Optional[JsonObject] = None) -> None:
        self.server: str = server.rstrip("/")
        self.id: str = game_id
        self.token: str = token
        self.seq: int = seq
        self.status: str = status
        self.adversary: Optional[str] = adversary
        self.params: Optional[JsonObject] = params
        self.observation: Optional[JsonObject] = observation
        self.last_reply: Optional[JsonObject] = None
        self._transport: Optional[Transport] = None

    def __repr__(self) -> str:
        return f"Game({self.adversary!r}, id={self.id!r}, seq={self.seq}, status={self.status!r})"

    @classmethod
    def create(cls, server: str, adversary: str, params: Optional[Mapping[str, Any]] = None,
               seed: Optional[int] = None, player: Optional[str] = None,
               max_steps: Optional[int] = None) -> Game:
        """Starts a game against `adversary` (e.g. "grid/map@1") with `params`; `seed`,
        `player` (a name shown in listings) and `max_steps` (a grid game ends `truncated`
        after that many steps) are optional."""
        body: JsonObject = {"adversary": adversary, "params": dict(params or {})}
        for key, value in (("seed", seed), ("player", player), ("max_steps", max_steps)):
            if value is not None:
                body[key] = value
        # Creation is not idempotent (a retry after a lost reply makes a second game); a lost
        # game costs nothing, so retrying is still the useful behaviour.
        reply: JsonObject = _call("POST", server.rstrip("/") + "/v1/games", body)
        game = cls(server, reply["id"], reply["token"], reply.get("seq", 0),
                   reply.get("status", "running"), reply.get("adversary"),
                   reply.get("params"), reply.get("observation"))
        game.last_reply = reply
        return game

    @classmethod
    def resume(cls, server: str, game_id: str, token: str) -> Game:
        """Picks up a game from its snapshot (after a crash): `seq` and status come from the
        server. Use `snapshot()` to rebuild what the robot knows."""
        game = cls(server, game_id, token)
        snap = game.snapshot()
        game.seq = int(snap["seq"])
        game.status = str(snap["status"])
        game.adversary = snap.get("adversary")
        game.params = snap.get("params")
        return game

    @property
    def running(self) -> bool:
        """Whether the game still accepts moves."""
        return self.status == "running"

    @property
    def url(self) -> str:
        """The game's URL on the server."""
        return f"{self.server}/v1/games/{urllib.parse.quote(self.id, safe='')}"

    def use_websocket(self) -> Game:
        """Sends the moves over the game's WebSocket from now on (one connection, the same
        rules and replies as HTTP). Needs the `ws` extra (`pip install "lowerbound[ws]"`,
        which installs `websockets`). Returns the game."""
        try:
            ws = importlib.import_module("lowerbound.ws")
        except ImportError as e:
            raise ImportError(
                "the WebSocket transport needs the ws extra: pip install 'lowerbound[ws]' "
                f"({e})") from e
        self.close()
        self._transport = ws.WebSocketTransport(self)
        return self

    def close(self) -> None:
        """Closes the WebSocket, if the game uses one (moves go over HTTP again)."""
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    def __enter__(self) -> Game:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def move(self, moves: Moves) -> JsonObject:
        """Sends moves: a string over N E S W for a grid game, a list of command objects for
        a line or rays game. Returns the reply (`seq`, `applied`, `status`, `observation`,
        `result` once ended). On `IllegalMove` the applied prefix counts: `seq` and `status`
        follow the server's (a batch of which nothing was applied is not accepted)."""
        body: JsonObject = {"seq": self.seq,
                            "moves": moves if isinstance(moves, str) else [dict(m) for m in moves]}
        try:
            if self._transport is not None:
                reply = self._transport.send(body)
            else:
                reply = _call("POST", self.url + "/moves", body, self.token)
        except IllegalMove as e:
            # The request was accepted up to the bad move: follow the server's seq.
            self.seq = int(e.problem.get("seq", self.seq))
            self.status = str(e.problem.get("game_status", self.status))
            self.observation = e.observation or self.observation
            raise
        self.seq = int(reply["seq"])
        self.status = str(reply["status"])
        self.observation = reply.get("observation")
        self.last_reply = reply
        return reply

    def snapshot(self) -> JsonObject:
        """The game as the server stores it (`GET /v1/games/{id}`): `seq`, `status`, and for
        a grid game `position`, `known` (every revealed cell) and `visited`."""
        snap: JsonObject = _call("GET", self.url)
        return snap

    def result(self) -> JsonObject:
        """The scored result with its certificate; raises ProblemError `game_running` before
        the game has ended."""
        result: JsonObject = _call("GET", self.url + "/result")
        return result

    def replay(self) -> List[JsonObject]:
        """The game's replay (`GET /v1/games/{id}/replay`): the header line, one line per
        accepted move request, and `{"result": ...}` once ended."""
        raw = _with_retries(f"GET {self.url}/replay",
                            lambda: _fetch("GET", self.url + "/replay",
                                           accept="application/x-ndjson"))
        return [json.loads(line) for line in raw.decode("utf-8").splitlines() if line.strip()]

    def picture(self) -> str:
        """The game's picture as it stands, SVG text (`GET /v1/games/{id}/picture.svg`)."""
        return self._picture("svg").decode("utf-8")

    def picture_png(self) -> bytes:
        """The game's picture as PNG bytes (`GET /v1/games/{id}/picture.png`)."""
        return self._picture("png")

    def save_picture(self, path: Union[str, Path]) -> Path:
        """Writes the game's picture to `path`: PNG when the name ends in `.png`, else SVG.
        Returns the path."""
        target = Path(path)
        png = target.suffix.lower() == ".png"
        target.write_bytes(self._picture("png" if png else "svg"))
        return target

    def _repr_svg_(self) -> str:
        """Jupyter shows a game as its picture."""
        return self.picture()

    def _picture(self, kind: str) -> bytes:
        url = f"{self.url}/picture.{kind}"
        accept = "image/png" if kind == "png" else "image/svg+xml"
        return _with_retries(f"GET {url}", lambda: _fetch("GET", url, accept=accept))
