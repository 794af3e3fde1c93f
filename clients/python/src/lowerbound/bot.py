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

When the strategy fails, the game it plays over HTTP is resigned (it raised, or returned
something that is not moves, or the bot was interrupted); after `MAX_ILLEGAL_MOVES` illegal
moves in a row the bot stops and leaves the game running, to be resumed with its token.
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
from typing import (TYPE_CHECKING, Any, Callable, Iterable, Iterator, List, Mapping, Optional,
                    Protocol, TextIO, Tuple, TypeVar, cast, runtime_checkable)

from .client import Game, IllegalMove, JsonObject, Moves, ProblemError, ServerUnreachable, log

if TYPE_CHECKING:
    from .protocol import Observation, Result

__all__ = ["Turn", "Strategy", "DecideFunction", "Player", "StrategyFailed",
           "TooManyIllegalMoves", "MAX_ILLEGAL_MOVES", "load_strategy", "parse_params",
           "play_game", "play_http", "play_bridge", "main"]

#: The bot stops after this many illegal moves in a row (as `lowerbound bridge`'s
#: `--max-illegal-answers` does by default); `--max-illegal-moves` changes it.
MAX_ILLEGAL_MOVES = 20

_T = TypeVar("_T")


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
    #: The moves of the request this turn answers (None on the first turn): with an
    #: observation of several steps, `GridMap.observe(turn.observation, turn.moves)` marks
    #: every cell on the way.
    moves: Optional[Moves] = None

    @property
    def problem(self) -> Optional[JsonObject]:
        """The problem after an illegal move (`code`, `detail`, `applied`, `index`,
        `reason`, ...), else None. The game goes on from the applied prefix."""
        problem = self.message.get("problem")
        return problem if isinstance(problem, dict) else None

    @property
    def observation(self) -> Observation:
        """What the last request revealed (for a grid game `position`, `steps`, `revealed`;
        for a line game `found`, `commands`)."""
        source = self.problem if self.problem is not None else self.message
        observation = source.get("observation")
        return cast("Observation", observation if isinstance(observation, dict) else {})

    @property
    def status(self) -> str:
        """`running`, `finished`, `truncated`, `resigned` or `abandoned`."""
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
    def result(self) -> Optional[Result]:
        """The result, in the reply of the move that ended the game."""
        result = self.message.get("result")
        return cast("Result", result) if isinstance(result, dict) else None


#: A strategy as a function: the turn in, the moves out.
DecideFunction = Callable[[Turn], Moves]


@runtime_checkable
class Strategy(Protocol):
    """A strategy as an object; `finish(turn)` is optional (see `Player`)."""

    def decide(self, turn: Turn) -> Moves:
        """The moves to send this turn."""
        ...


class StrategyFailed(Exception):
    """The strategy did not give moves: it raised (the exception is `__cause__`, with its
    traceback) or returned something that is not moves (`__cause__` is None). The message
    is one line."""


class TooManyIllegalMoves(Exception):
    """The strategy made `MAX_ILLEGAL_MOVES` (or `max_illegal`) illegal moves in a row;
    `last` is the last refusal. The game is left running, resumable with its token."""

    def __init__(self, count: int, last: IllegalMove) -> None:
        self.count = count
        self.last = last
        super().__init__(f"{count} illegal moves in a row, the last: {last.detail}")


def _strategy_call(what: str, call: Callable[[], _T]) -> _T:
    """Runs the strategy's own code; what it raises comes back as `StrategyFailed` from it."""
    try:
        return call()
    except Exception as e:
        raise StrategyFailed(f"the strategy raised in {what}: {type(e).__name__}: {e}") from e


class Player:
    """A loaded strategy, ready for one game: `decide` checks what it returns."""

    def __init__(self, target: Any) -> None:
        decide = target.decide if isinstance(target, Strategy) else target
        if not callable(decide):
            raise TypeError(f"{target!r} is neither a function nor has a decide method")
        self._decide: DecideFunction = decide
        self._finish: Optional[Callable[[Turn], None]] = getattr(target, "finish", None)

    def decide(self, turn: Turn) -> Moves:
        """The strategy's moves for `turn`: a non-empty string or list. Raises
        `StrategyFailed` when the strategy raises or returns something else."""
        moves = _strategy_call(f"decide() at seq {turn.seq}", lambda: self._decide(turn))
        if isinstance(moves, str):
            return moves.strip()
        if isinstance(moves, (list, tuple)) and all(isinstance(m, Mapping) for m in moves):
            return [dict(m) for m in moves]
        raise StrategyFailed(f"the strategy returned {moves!r} at seq {turn.seq}: a string "
                             "over N E S W or a list of command objects is needed")

    def finish(self, turn: Turn) -> None:
        """Tells the strategy the game has ended, if it asked to be told."""
        finish = self._finish
        if finish is not None:
            _strategy_call("finish()", lambda: finish(turn))


def _split_strategy(spec: str) -> Tuple[str, str]:
    """`MODULE:NAME` or `FILE.py:NAME` as `(where, name)`, NAME `decide` when not given (a
    colon that does not start a name, as in `C:\\bots\\bot.py`, is part of the file)."""
    where, sep, name = spec.rpartition(":")
    if not sep or not name.replace(".", "").replace("_", "a").isalnum():
        where, name = spec, "decide"
    return where, name


def _is_file(where: str) -> bool:
    """Whether the `where` of a strategy names a file (`bot.py`, `bots/dfs`) rather than a
    module (`mybot`, `bots.dfs`)."""
    return where.endswith(".py") or os.sep in where or "/" in where


def load_strategy(spec: str) -> Callable[[], Player]:
    """Finds `MODULE:NAME` or `FILE.py:NAME` (NAME defaults to `decide`) and returns a
    function that makes one `Player` per game: a new instance when NAME is a class (its
    constructor raising is `StrategyFailed`)."""
    where, name = _split_strategy(spec)
    if _is_file(where):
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
        try:
            module = importlib.import_module(where)
        except ModuleNotFoundError as e:
            # The module named is not there (not a module it imports: that one's traceback
            # says more).
            if e.name is None or not (where == e.name or where.startswith(e.name + ".")):
                raise
            raise SystemExit(f"lowerbound-bot: no module {where} in the working directory or "
                             "on the Python path") from None
    target: Any = module
    for part in name.split("."):
        try:
            target = getattr(target, part)
        except AttributeError:
            raise SystemExit(f"lowerbound-bot: {where} has no {name}") from None
    if inspect.isclass(target):
        cls = target
        return lambda: Player(_strategy_call(f"{cls.__name__}()", cls))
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


def _turn_of(message: Mapping[str, Any], first: Optional[Turn],
             moves: Optional[Moves] = None) -> Turn:
    if first is None:
        return Turn(dict(message), adversary=str(message.get("adversary", "")),
                    params=dict(message.get("params") or {}), game=str(message.get("id", "")),
                    first=True)
    return Turn(dict(message), adversary=first.adversary, params=first.params,
                game=first.game, moves=moves)


def play_game(game: Game, make_player: Callable[[], Player], websocket: bool = False,
              max_illegal: int = MAX_ILLEGAL_MOVES) -> Game:
    """Plays a created game to the end with the strategy; returns the ended game.

    - The strategy fails (`StrategyFailed`: it raised, or returned no moves) or the bot is
      interrupted (`KeyboardInterrupt`): the game is resigned and the exception raised on.
    - `max_illegal` illegal moves in a row: `TooManyIllegalMoves`, the game left running.
    - A refusal of the server or an unreachable server (`ProblemError`,
      `ServerUnreachable`) is raised as it is; the game is left running."""
    turn: Optional[Turn] = None
    try:
        strategy = make_player()
        if websocket:
            game.use_websocket()
        assert game.last_reply is not None
        first = _turn_of(game.last_reply, None)
        turn = first
        illegal = 0
        while game.running:
            moves = strategy.decide(turn)
            try:
                turn = _turn_of(game.move(moves), first, moves)
                illegal = 0
            except IllegalMove as e:
                illegal += 1
                if illegal >= max_illegal:
                    raise TooManyIllegalMoves(illegal, e) from None
                turn = _turn_of({"problem": e.problem}, first, moves)
        strategy.finish(turn)
    except (StrategyFailed, KeyboardInterrupt, SystemExit) as e:
        _resign_quietly(game, e)
        raise
    finally:
        game.close()
    return game


def _resign_quietly(game: Game, why: BaseException) -> None:
    if not game.running:
        return
    try:
        game.resign()
    except (ProblemError, ServerUnreachable) as e:
        log.warning("game %s: could not resign it after %s: %s", game.id, type(why).__name__, e)


def play_http(make_player: Callable[[], Player], server: str, adversary: str,
              params: Optional[Mapping[str, Any]] = None, seed: Optional[int] = None,
              max_steps: Optional[int] = None, player: Optional[str] = None,
              websocket: bool = False, max_illegal: int = MAX_ILLEGAL_MOVES) -> Game:
    """Creates a game and plays it to the end with the strategy (see `play_game`)."""
    game = Game.create(server, adversary, params, seed=seed, player=player,
                       max_steps=max_steps)
    return play_game(game, make_player, websocket=websocket, max_illegal=max_illegal)


def play_bridge(make_player: Callable[[], Player], stdin: Iterable[str], stdout: TextIO) -> int:
    """Plays the turns `lowerbound bridge` writes on `stdin`, answering each running turn with
    one line `{"moves": M}` on `stdout`. Returns the number of turns answered. (The game is
    the bridge's: the bot neither resigns it nor resumes it.)"""
    strategy: Optional[Player] = None
    first: Optional[Turn] = None
    turn: Optional[Turn] = None
    moves: Optional[Moves] = None
    answered = 0
    for line in stdin:
        if not line.strip():
            continue
        message = json.loads(line)
        if not isinstance(message, dict):
            raise ValueError(f"the bridge wrote {line!r}, not a JSON object")
        turn = _turn_of(message, first, moves)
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


def _summary(game: Game, result: Mapping[str, Any]) -> JsonObject:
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
               "or a class with a decide(turn) method (see the README). Exit status: 0 the "
               "game finished, 1 it ended otherwise (truncated), 2 the server refused a "
               "request or could not be reached, 3 the strategy failed (it raised, returned "
               "no moves, or made --max-illegal-moves illegal moves in a row), 130 "
               "interrupted.")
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
    ap.add_argument("--max-illegal-moves", type=int, default=MAX_ILLEGAL_MOVES, metavar="N",
                    help="stop after N illegal moves in a row, the game left running "
                         f"(default {MAX_ILLEGAL_MOVES})")
    ap.add_argument("--json", action="store_true", help="print the whole result object")
    ap.add_argument("--check", action="store_true",
                    help="only load the strategy and make one player, then exit (status 0: it "
                         "loads); what lowerbound-hunt does first")
    return ap


def _print_strategy_traceback(e: StrategyFailed) -> None:
    """The traceback of what the strategy raised, its own frames only."""
    cause = e.__cause__
    if cause is not None:
        # The first frames are the bot's calls into the strategy: leave them out.
        tb = cause.__traceback__
        while tb is not None and tb.tb_frame.f_code.co_filename == __file__:
            tb = tb.tb_next
        traceback.print_exception(type(cause), cause, tb, file=sys.stderr)


def _print_strategy_failure(e: StrategyFailed, game: str, after: str) -> None:
    """The strategy's own traceback (its frames only), then one line naming the game."""
    _print_strategy_traceback(e)
    print(f"lowerbound-bot: game {game}: {e}{after}", file=sys.stderr)


def _check(spec: str) -> int:
    """`--check`: loads the strategy and makes one player as a game would (a class's
    constructor runs); 0 when that works, 3 when the strategy fails. A strategy that is not
    there exits with the loader's one line."""
    try:
        load_strategy(spec)()
    except StrategyFailed as e:
        _print_strategy_traceback(e)
        print(f"lowerbound-bot: {spec}: {e}", file=sys.stderr)
        return 3
    except TypeError as e:  # Player: neither a function nor an object with decide
        print(f"lowerbound-bot: {spec}: {e}", file=sys.stderr)
        return 3
    print(f"lowerbound-bot: {spec} loads")
    return 0


def _bridge(args: argparse.Namespace) -> int:
    # Standard output is the bridge's channel: anything the strategy prints goes to
    # standard error instead, so a stray print cannot be taken for moves.
    channel = sys.stdout
    sys.stdout = sys.stderr
    first: List[str] = []  # the game's id, once the first line is read
    try:
        make_player = load_strategy(args.strategy)
        play_bridge(make_player, _lines(sys.stdin, first), channel)
    except StrategyFailed as e:
        _print_strategy_failure(e, first[0] if first else "?", "")
        return 3
    except KeyboardInterrupt:
        print(f"lowerbound-bot: game {first[0] if first else '?'}: interrupted", file=sys.stderr)
        return 130
    except ValueError as e:  # a line that is not the bridge's JSON
        print(f"lowerbound-bot: game {first[0] if first else '?'}: {e}", file=sys.stderr)
        return 2
    finally:
        sys.stdout = channel
    return 0


def _lines(stream: TextIO, first: List[str]) -> Iterator[str]:
    """Standard input line by line, noting the game id of the first line in `first` (for
    messages)."""
    for line in stream:
        if not first and line.strip():
            try:
                first.append(str(json.loads(line).get("id", "?")))
            except (ValueError, AttributeError):
                first.append("?")
        yield line


def main(argv: Optional[List[str]] = None) -> int:
    """The console script. Exit status: 0 the game finished, 1 it ended otherwise
    (truncated), 2 the server refused a request or could not be reached, 3 the strategy
    failed, 130 interrupted. Every message about a game names its id, and the token when the
    game is left running (to resume it)."""
    args = _parser().parse_args(argv)
    if args.check:
        return _check(args.strategy)
    if args.bridge:
        return _bridge(args)
    make_player = load_strategy(args.strategy)
    try:
        game = Game.create(args.server, args.adversary, parse_params(args.param),
                           seed=args.seed, max_steps=args.max_steps,
                           player=args.player or "lowerbound-bot " + Path(args.strategy).name)
    except (ProblemError, ServerUnreachable) as e:
        print(f"lowerbound-bot: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lowerbound-bot: interrupted", file=sys.stderr)
        return 130
    left = (f"; the game is still running: resume it with Game.resume({game.server!r}, "
            f"{game.id!r}, {game.token!r})")
    resigned = "; the game was resigned"
    try:
        play_game(game, make_player, websocket=args.ws, max_illegal=args.max_illegal_moves)
        result = game.result()
    except StrategyFailed as e:
        _print_strategy_failure(e, game.id, resigned if game.status == "resigned" else left)
        return 3
    except TooManyIllegalMoves as e:
        print(f"lowerbound-bot: game {game.id}: {e}{left}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"lowerbound-bot: game {game.id}: interrupted"
              f"{resigned if game.status == 'resigned' else left}", file=sys.stderr)
        return 130
    except (ProblemError, ServerUnreachable) as e:
        text = str(e) if isinstance(e, ProblemError) else f"game {game.id}: {e}"
        print(f"lowerbound-bot: {text}{left if game.running else ''}", file=sys.stderr)
        return 2
    summary = _summary(game, result)
    ratio: Mapping[str, Any] = result.get("ratio") or {}
    print(f"game {game.id}: {result.get('status')}, ratio "
          f"{ratio.get('num')}/{ratio.get('den')} ({ratio.get('value')})", file=sys.stderr)
    print(json.dumps(result if args.json else summary))
    return 0 if result.get("status") == "finished" else 1


if __name__ == "__main__":
    sys.exit(main())
