"""`lowerbound-bot`: runs a strategy function (or class) as a player.

    lowerbound-bot mybot:decide --server http://127.0.0.1:8080 --adversary grid/corridor-2@1 --param q=6
    lowerbound bridge --exec "lowerbound-bot mybot:decide --bridge" --adversary grid/corridor-2@1

Without `--bridge` the bot creates a game and plays it over HTTP (`--ws`: over the game's
WebSocket), then prints the result. With `--bridge` it speaks the protocol of `lowerbound
bridge --exec`: one JSON line per turn on standard input, one line of moves per turn on
standard output.

The strategy is named `MODULE:NAME` (a module on the Python path or in the working directory)
or `FILE.py:NAME`; NAME defaults to `decide`. It is one of

- a function `decide(turn: Turn) -> Moves`, called once per turn;
- a class whose instances have `decide(turn: Turn) -> Moves` (and, optionally,
  `finish(turn: Turn) -> None`, called with the last turn): one instance per game, made with
  no arguments;
- an object with such a `decide` method.

`Moves` is a string over N E S W for a grid game, a list of command objects for a line or
rays game (`[{"dir": "+", "length": "3"}]`, `[{"ray": 0, "depth": "2"}]`).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import inspect
import json
import os
import sys
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, List, Mapping, Optional, Protocol, TextIO, runtime_checkable

from .client import Game, IllegalMove, JsonObject, Moves, ProblemError, ServerUnreachable

__all__ = ["Turn", "Strategy", "DecideFunction", "Player", "load_strategy", "parse_params",
           "play_http", "play_bridge", "main"]


@dataclass(frozen=True)
class Turn:
    """One turn of a game, as the strategy sees it.

    `message` is the JSON the server (or the bridge) sent: the creation reply on the first
    turn, then each move reply, or `{"problem": {...}}` after an illegal move. The properties
    read it the same way in both modes."""

    message: JsonObject
    #: The adversary's id, e.g. `grid/corridor-2@1`.
    adversary: str = ""
    #: The game's parameters, defaults filled in.
    params: JsonObject = field(default_factory=dict)
    #: The game's id.
    game: str = ""
    #: Whether this is the first turn (the creation reply).
    first: bool = False

    @property
    def problem(self) -> Optional[JsonObject]:
        """The problem after an illegal move (`code`, `detail`, `applied`, `index`,
        `reason`, ...), else None. The game goes on from the applied prefix."""
        problem = self.message.get("problem")
        return problem if isinstance(problem, dict) else None

    @property
    def observation(self) -> JsonObject:
        """What the last request revealed (for a grid game `position`, `steps`, `revealed`;
        for a line game `found`, `commands`)."""
        source = self.problem if self.problem is not None else self.message
        observation = source.get("observation")
        return observation if isinstance(observation, dict) else {}

    @property
    def status(self) -> str:
        """`running`, `finished` or `truncated`."""
        if self.problem is not None:
            return str(self.problem.get("game_status", "running"))
        return str(self.message.get("status", "running"))

    @property
    def running(self) -> bool:
        """Whether the game waits for moves."""
        return self.status == "running"

    @property
    def seq(self) -> int:
        """The `seq` of the next move request."""
        source = self.problem if self.problem is not None else self.message
        return int(source.get("seq", 0))

    @property
    def family(self) -> str:
        """`grid`, `line` or `rays`: the part of the adversary id before the slash."""
        return self.adversary.partition("/")[0]

    @property
    def result(self) -> Optional[JsonObject]:
        """The result, in the reply of the move that ended the game."""
        result = self.message.get("result")
        return result if isinstance(result, dict) else None


#: A strategy as a function: the turn in, the moves out.
DecideFunction = Callable[[Turn], Moves]


@runtime_checkable
class Strategy(Protocol):
    """A strategy as an object; `finish(turn)` is optional (see `Player`)."""

    def decide(self, turn: Turn) -> Moves:
        """The moves to send this turn."""
        ...


class Player:
    """A loaded strategy, ready for one game: `decide` checks what it returns."""

    def __init__(self, target: Any) -> None:
        decide = target.decide if isinstance(target, Strategy) else target
        if not callable(decide):
            raise TypeError(f"{target!r} is neither a function nor has a decide method")
        self._decide: DecideFunction = decide
        self._finish: Optional[Callable[[Turn], None]] = getattr(target, "finish", None)

    def decide(self, turn: Turn) -> Moves:
        """The strategy's moves for `turn`: a non-empty string or list."""
        moves = self._decide(turn)
        if isinstance(moves, str):
            return moves.strip()
        if isinstance(moves, (list, tuple)) and all(isinstance(m, Mapping) for m in moves):
            return [dict(m) for m in moves]
        raise TypeError(f"the strategy returned {moves!r}: a string over N E S W "
                        "or a list of command objects is needed")

    def finish(self, turn: Turn) -> None:
        """Tells the strategy the game has ended, if it asked to be told."""
        if self._finish is not None:
            self._finish(turn)


def load_strategy(spec: str) -> Callable[[], Player]:
    """Finds `MODULE:NAME` or `FILE.py:NAME` (NAME defaults to `decide`) and returns a
    function that makes one `Player` per game: a new instance when NAME is a class."""
    where, sep, name = spec.rpartition(":")
    if not sep or not name.replace(".", "").replace("_", "a").isalnum():
        where, name = spec, "decide"
    if where.endswith(".py") or os.sep in where or "/" in where:
        path = Path(where).resolve()
        if not path.is_file():
            raise SystemExit(f"lowerbound-bot: no file {where}")
        loader_spec = importlib.util.spec_from_file_location(path.stem, path)
        if loader_spec is None or loader_spec.loader is None:
            raise SystemExit(f"lowerbound-bot: cannot load {where}")
        module = importlib.util.module_from_spec(loader_spec)
        sys.modules[path.stem] = module
        sys.path.insert(0, str(path.parent))
        loader_spec.loader.exec_module(module)
    else:
        # A console script's path does not include the working directory: add it, so that
        # `lowerbound-bot mybot:decide` finds ./mybot.py as `python -m` would.
        sys.path.insert(0, os.getcwd())
        module = importlib.import_module(where)
    target: Any = module
    for part in name.split("."):
        try:
            target = getattr(target, part)
        except AttributeError:
            raise SystemExit(f"lowerbound-bot: {where} has no {name}") from None
    if inspect.isclass(target):
        cls = target
        return lambda: Player(cls())
    return lambda: Player(target)


def parse_params(pairs: List[str]) -> JsonObject:
    """`KEY=VALUE` pairs; VALUE is read as JSON when it parses (`q=8`), else as a string
    (`map=empty-8-8`), as `lowerbound play --param` does."""
    params: JsonObject = {}
    for pair in pairs:
        key, eq, value = pair.partition("=")
        if not eq or not key:
            raise SystemExit(f"lowerbound-bot: --param {pair!r} is not KEY=VALUE")
        try:
            params[key] = json.loads(value)
        except ValueError:
            params[key] = value
    return params


def _turn_of(message: JsonObject, first: Optional[Turn]) -> Turn:
    if first is None:
        return Turn(message, adversary=str(message.get("adversary", "")),
                    params=dict(message.get("params") or {}), game=str(message.get("id", "")),
                    first=True)
    return Turn(message, adversary=first.adversary, params=first.params, game=first.game)


def play_http(make_player: Callable[[], Player], server: str, adversary: str,
              params: Optional[Mapping[str, Any]] = None, seed: Optional[int] = None,
              max_steps: Optional[int] = None, player: Optional[str] = None,
              websocket: bool = False, max_illegal: int = 100) -> Game:
    """Creates a game and plays it to the end with the strategy; returns the ended game.
    Stops with `RuntimeError` after `max_illegal` illegal moves in a row (the game stays
    resumable)."""
    game = Game.create(server, adversary, params, seed=seed, player=player,
                       max_steps=max_steps)
    strategy = make_player()
    if websocket:
        game.use_websocket()
    assert game.last_reply is not None
    first = _turn_of(game.last_reply, None)
    turn = first
    illegal = 0
    try:
        while game.running:
            moves = strategy.decide(turn)
            try:
                turn = _turn_of(game.move(moves), first)
                illegal = 0
            except IllegalMove as e:
                illegal += 1
                if illegal >= max_illegal:
                    raise RuntimeError(f"{illegal} illegal moves in a row; the last: {e}") from e
                turn = _turn_of({"problem": e.problem}, first)
    finally:
        game.close()
    strategy.finish(turn)
    return game


def play_bridge(make_player: Callable[[], Player], stdin: TextIO, stdout: TextIO) -> int:
    """Plays the turns `lowerbound bridge` writes on `stdin`, answering each running turn with
    one line `{"moves": M}` on `stdout`. Returns the number of turns answered."""
    strategy: Optional[Player] = None
    first: Optional[Turn] = None
    turn: Optional[Turn] = None
    answered = 0
    for line in stdin:
        if not line.strip():
            continue
        message = json.loads(line)
        if not isinstance(message, dict):
            raise ValueError(f"the bridge wrote {line!r}, not a JSON object")
        turn = _turn_of(message, first)
        if first is None:
            first = turn
            strategy = make_player()
        assert strategy is not None
        if not turn.running:
            break
        moves = strategy.decide(turn)
        stdout.write(json.dumps({"moves": moves}) + "\n")
        stdout.flush()
        answered += 1
    if strategy is not None and turn is not None:
        strategy.finish(turn)
    return answered


def _summary(game: Game, result: JsonObject) -> JsonObject:
    summary: JsonObject = {"game": game.id, "adversary": game.adversary,
                           "status": result.get("status"), "ratio": result.get("ratio")}
    if "steps" in result:
        summary["steps"] = result["steps"]
    opt = result.get("opt")
    if isinstance(opt, dict):
        summary["opt"] = opt.get("length")
        summary["exact"] = opt.get("exact")
    if "steps" not in result:
        summary["commands"] = game.seq
    return summary


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="lowerbound-bot",
        description="Run a strategy function against a lowerbound adversary, over HTTP or "
                    "as the program of `lowerbound bridge --exec`.",
        epilog="The strategy: MODULE:NAME or FILE.py:NAME, a function decide(turn) -> moves "
               "or a class with a decide(turn) method (see the README).")
    ap.add_argument("strategy", help="MODULE:NAME or FILE.py:NAME (NAME defaults to decide)")
    ap.add_argument("--bridge", action="store_true",
                    help="read turns on stdin and write moves on stdout (lowerbound bridge --exec)")
    ap.add_argument("--server", default=os.environ.get("LOWERBOUND_SERVER", "http://127.0.0.1:8080"),
                    help="the server (default: $LOWERBOUND_SERVER or http://127.0.0.1:8080)")
    ap.add_argument("--adversary", default="grid/corridor-2@1", help="adversary id")
    ap.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                    help="an adversary parameter (VALUE as JSON when it parses), repeatable")
    ap.add_argument("--seed", type=int, help="the game's seed")
    ap.add_argument("--max-steps", type=int, help="end a grid game as truncated after this many steps")
    ap.add_argument("--player", default=None, help="the player name shown in listings")
    ap.add_argument("--ws", action="store_true", help="send the moves over the WebSocket (ws extra)")
    ap.add_argument("--json", action="store_true", help="print the whole result object")
    return ap


def main(argv: Optional[List[str]] = None) -> int:
    """The console script. Exit status: 0 the game finished, 1 it ended truncated, 2 the
    server refused a request or could not be reached, 3 the strategy failed."""
    args = _parser().parse_args(argv)
    if args.bridge:
        # Standard output is the bridge's channel: anything the strategy prints goes to
        # standard error instead, so a stray print cannot be taken for moves.
        channel = sys.stdout
        sys.stdout = sys.stderr
        try:
            make_player = load_strategy(args.strategy)
            play_bridge(make_player, sys.stdin, channel)
        except Exception:  # the strategy's own failure, whatever it is: show it
            traceback.print_exc()
            return 3
        finally:
            sys.stdout = channel
        return 0
    make_player = load_strategy(args.strategy)
    try:
        game = play_http(make_player, args.server, args.adversary, parse_params(args.param),
                         seed=args.seed, max_steps=args.max_steps,
                         player=args.player or "lowerbound-bot " + Path(args.strategy).name,
                         websocket=args.ws)
        result = game.result()
    except (ProblemError, ServerUnreachable) as e:
        print(f"lowerbound-bot: {e}", file=sys.stderr)
        return 2
    except Exception:  # the strategy's own failure, whatever it is: show it
        traceback.print_exc()
        return 3
    summary = _summary(game, result)
    ratio = result.get("ratio") or {}
    print(f"game {game.id}: {result.get('status')}, ratio "
          f"{ratio.get('num')}/{ratio.get('den')} ({ratio.get('value')})", file=sys.stderr)
    print(json.dumps(result if args.json else summary))
    return 0 if result.get("status") == "finished" else 1


if __name__ == "__main__":
    sys.exit(main())
