"""`lowerbound-hunt`: the polygon on which your own strategy does worst.

    lowerbound-hunt mybot:MyBot --cells 40 --budget 60

    from lowerbound.hunt import hunt
    result = hunt("mybot:MyBot", cells=40, budget=60)
    print(result["ratio"], result["rows"])

The search is `lowerbound hunt --exec`, run by the `lowerbound` binary: it scores polygons of
at most `cells` cells by the strategy's steps over OPT (exact), by local search from random
polygons, shrinks the worst it finds and reports it. The strategy (`MODULE:NAME` or
`FILE.py:NAME`, as `lowerbound-bot` takes it) plays each polygon as the program
`python -m lowerbound.bot MODULE:NAME --bridge`, with this interpreter, from the working
directory; before the hunt starts it is loaded once that way (`lowerbound-bot --check`), so
that a name that is not there fails at once. The games are played on `server` (by default
`$LOWERBOUND_SERVER`), else on a server the binary starts on loopback for itself.

The binary is `binary` (`--lowerbound PATH`), else `$LOWERBOUND_BIN`, else `lowerbound` on
the PATH (`cargo build --release` makes `target/release/lowerbound`). Only a strategy that
plays the same polygon the same way every time gives a reproducible hunt: the same seed and
games then find the same polygon.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import IO, Deque, List, Literal, Optional, TextIO, Tuple, TypedDict, Union, cast

from .bot import _is_file, _split_strategy
from .protocol import Ratio

__all__ = ["HuntResult", "HuntGame", "HuntError", "BinaryNotFound", "find_binary",
           "bridge_command", "hunt_command", "hunt", "main"]

#: How to name the binary when it is not found.
_WHERE = ("give --lowerbound PATH (binary=PATH in Python), set LOWERBOUND_BIN, or put "
          "lowerbound on the PATH; `cargo build --release` makes target/release/lowerbound")


class HuntGame(TypedDict):
    """The worst polygon played again on the server (with `server`): the game's id, the ratio
    the server certified (the hunt fails unless it is the hunt's) and the address of its
    picture."""

    id: str
    ratio: Ratio
    picture: str


class HuntResult(TypedDict):
    """What `lowerbound hunt --json` prints: the worst polygon found and how it was found.

    `strategy` is the program's name (`python3 -m lowerbound.bot mybot:MyBot --bridge`),
    `games` the polygons scored, `rows` the polygon (`#` blocked, `.` free, `S` the start),
    `cells` its free cells, `steps` the strategy's tour on it, `opt` the optimal tour (proven),
    `ratio` the exact `steps / opt`, `game` the replay on the server (None without one)."""

    strategy: str
    family: Literal["simple", "holes"]
    method: Literal["local", "random"]
    games: int
    seed: int
    rows: List[str]
    cells: int
    steps: int
    opt: int
    ratio: Ratio
    game: Optional[HuntGame]


class HuntError(Exception):
    """The hunt did not give a result: the strategy does not load, the binary is missing, or
    `lowerbound hunt` failed. The message is one line (the binary's own, when it said why);
    `returncode` is the exit status of what failed (None when nothing ran) and `stderr` the
    last lines it wrote on standard error."""

    def __init__(self, message: str, returncode: Optional[int] = None,
                 stderr: Optional[List[str]] = None) -> None:
        super().__init__(message)
        self.returncode = returncode
        self.stderr = stderr or []


class BinaryNotFound(HuntError):
    """No `lowerbound` binary where it was looked for."""


def find_binary(binary: Union[str, "os.PathLike[str]", None] = None) -> str:
    """The `lowerbound` binary: `binary`, else `$LOWERBOUND_BIN`, else `lowerbound` on the
    PATH. Raises `BinaryNotFound` (one line, saying how to give it) when it is not there."""
    if binary is not None:
        given, source = os.fspath(binary), "given"
    elif os.environ.get("LOWERBOUND_BIN"):
        given, source = os.environ["LOWERBOUND_BIN"], "LOWERBOUND_BIN"
    else:
        given, source = "lowerbound", ""
    found = shutil.which(given)
    if found is None:
        where = f"at {given} ({source})" if source else "on the PATH"
        raise BinaryNotFound(f"no lowerbound binary {where}: {_WHERE}")
    return found


def bridge_command(strategy: str) -> str:
    """The program the hunt runs once per polygon: this interpreter running `lowerbound.bot`
    on `strategy` in bridge mode, quoted for the shell. A `FILE.py` is made absolute; a module
    is found as `lowerbound-bot` finds it (the working directory, the Python path)."""
    return shlex.join([sys.executable, "-m", "lowerbound.bot", _absolute(strategy), "--bridge"])


def _absolute(strategy: str) -> str:
    """The strategy with its `FILE.py` made absolute (a module stays as it is)."""
    where, name = _split_strategy(strategy)
    return f"{Path(where).resolve()}:{name}" if _is_file(where) else strategy


def _box(box: Union[str, Tuple[int, int]]) -> str:
    return box if isinstance(box, str) else f"{box[0]}x{box[1]}"


def hunt_command(strategy: str, *, cells: Optional[int] = None, games: Optional[int] = None,
                 budget: Optional[float] = None, family: Optional[str] = None,
                 box: Union[str, Tuple[int, int], None] = None, seed: Optional[int] = None,
                 jobs: Optional[int] = None, method: Optional[str] = None,
                 out: Union[str, "os.PathLike[str]", None] = None, server: Optional[str] = None,
                 turn_timeout: Optional[int] = None, as_json: bool = False,
                 binary: Union[str, "os.PathLike[str]", None] = None) -> List[str]:
    """The command line of `lowerbound hunt --exec` for `strategy` (see `hunt` for the
    arguments; None leaves the binary's default; `as_json`: `--json`, the result object
    instead of a summary). Raises `BinaryNotFound`."""
    command = [find_binary(binary), "hunt", "--exec", bridge_command(strategy)]
    options: List[Tuple[str, object]] = [
        ("--family", family), ("--cells", cells), ("--box", None if box is None else _box(box)),
        ("--games", games), ("--budget", budget), ("--seed", seed), ("--jobs", jobs),
        ("--method", method), ("--out", None if out is None else os.fspath(out)),
        ("--server", server or None), ("--turn-timeout", turn_timeout)]
    for flag, value in options:
        if value is not None:
            command += [flag, str(value)]
    if as_json:
        command.append("--json")
    return command


def _environment() -> "dict[str, str]":
    """The binary's environment: ours without `LOWERBOUND_SERVER`, which it would read as its
    `--server` (the server is passed explicitly, or not at all)."""
    env = dict(os.environ)
    env.pop("LOWERBOUND_SERVER", None)
    return env


def _default_server(server: Optional[str]) -> Optional[str]:
    """`server`, else `$LOWERBOUND_SERVER`; an empty one is none (the hunt's own server)."""
    if server is None:
        server = os.environ.get("LOWERBOUND_SERVER")
    return server or None


def _check(strategy: str, stderr: TextIO) -> None:
    """Loads the strategy once as the hunt's program will (`lowerbound-bot --check`, this
    interpreter, the working directory): raises `HuntError` with the loader's message when
    it does not load, after copying what it wrote to `stderr`."""
    done = subprocess.run([sys.executable, "-m", "lowerbound.bot", _absolute(strategy),
                           "--check"], stdin=subprocess.DEVNULL, capture_output=True,
                          text=True, errors="replace", env=_environment())
    if done.returncode != 0:
        lines = done.stderr.splitlines()
        stderr.write(done.stderr)
        stderr.flush()
        last = next((line for line in reversed(lines) if line.strip()),
                    f"lowerbound-bot --check exited with status {done.returncode}")
        raise HuntError(last, done.returncode, lines[-20:])


def _copy_lines(source: IO[bytes], to: TextIO, kept: Deque[str]) -> None:
    """Copies `source` to `to` line by line as it comes, keeping the last lines in `kept`."""
    for raw in iter(source.readline, b""):
        line = raw.decode("utf-8", "replace")
        kept.append(line.rstrip("\n"))
        try:
            to.write(line)
            to.flush()
        except (OSError, ValueError):  # `to` closed: keep draining the pipe
            pass
    source.close()


def _stop(process: "subprocess.Popen[bytes]") -> None:
    """Stops the hunt as Ctrl-C at a terminal does (SIGINT: the binary resigns the game in
    play and stops its server), then harder if it lingers. SIGINT is sent again: one that
    comes while the binary starts a game can go unheard."""
    if sys.platform != "win32":
        for sig, wait in ((signal.SIGINT, 1), (signal.SIGINT, 1), (signal.SIGINT, 3),
                          (signal.SIGTERM, 5)):
            if process.poll() is not None:
                return
            process.send_signal(sig)
            try:
                process.wait(timeout=wait)
                return
            except subprocess.TimeoutExpired:
                pass
    if process.poll() is None:
        process.kill()
        process.wait()


def _run(command: List[str], stderr: TextIO) -> Tuple[int, str, List[str]]:
    """Runs the hunt: its standard error copied to `stderr` line by line as it comes (the
    progress lines, and what the strategy's runs write there), its standard output collected.
    Returns the exit status (128 + N for a signal N, as a shell says it), the standard output
    and the last lines of standard error. Interrupted (Ctrl-C, `KeyboardInterrupt`), it stops
    the hunt first and raises on."""
    kept: Deque[str] = collections.deque(maxlen=20)
    process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, env=_environment())
    assert process.stdout is not None and process.stderr is not None
    copier = threading.Thread(target=_copy_lines, args=(process.stderr, stderr, kept),
                              daemon=True)
    copier.start()
    try:
        out = process.stdout.read()
        code = process.wait()
    except BaseException:
        _stop(process)
        raise
    finally:
        process.stdout.close()
        # The strategy's runs write on the same pipe: wait a moment for their last lines.
        copier.join(timeout=5)
    return (128 - code if code < 0 else code), out.decode("utf-8", "replace"), list(kept)


def _failure(code: int, lines: List[str]) -> HuntError:
    """The binary's reason (its `lowerbound hunt: ...` line), else its exit status."""
    said = [line for line in lines if line.startswith("lowerbound hunt:")]
    return HuntError(said[-1] if said else f"lowerbound hunt exited with status {code}",
                     code, lines)


def hunt(strategy: str, *, cells: Optional[int] = None, games: Optional[int] = None,
         budget: Optional[float] = None, family: Optional[Literal["simple", "holes"]] = None,
         box: Union[str, Tuple[int, int], None] = None, seed: Optional[int] = None,
         jobs: Optional[int] = None, method: Optional[Literal["local", "random"]] = None,
         out: Union[str, "os.PathLike[str]", None] = None, server: Optional[str] = None,
         turn_timeout: Optional[int] = None,
         binary: Union[str, "os.PathLike[str]", None] = None,
         stderr: Optional[TextIO] = None) -> HuntResult:
    """Hunts the polygon on which `strategy` (`MODULE:NAME` or `FILE.py:NAME`) does worst and
    returns the result. None leaves the binary's default:

    - `cells`: the most cells a polygon may have (30); `box`: a box it must fit in, `"5x7"`
      or `(5, 7)`; `family`: `"simple"` polygons (the default) or with `"holes"`;
    - `games`: how many polygons to score (2000); `budget`: stop after this many seconds
      even if games are left (the result then depends on the machine); `seed` (0): the same
      seed, games and `jobs` (1, hunts at once) find the same polygon; `method`: `"local"`
      search (the default) or `"random"` sampling only;
    - `out`: write the worst polygon there as a MovingAI `.map` file;
    - `server`: play the games there and the worst again, its game in the result's `game`
      (default `$LOWERBOUND_SERVER`; `""` or unset: a server the binary starts on loopback);
    - `turn_timeout`: the seconds the strategy may think about one turn (30);
    - `binary`: the `lowerbound` binary (default `$LOWERBOUND_BIN`, else on the PATH);
    - `stderr`: where the hunt's progress lines (one a second) and whatever the strategy's
      runs write on standard error go, line by line (default `sys.stderr`).

    Raises `BinaryNotFound`, or `HuntError` (one line) when the strategy does not load or the
    hunt fails (the binary names the polygon a failing strategy could not play). Interrupted
    (`KeyboardInterrupt`), it stops the hunt and raises on."""
    to = sys.stderr if stderr is None else stderr
    command = hunt_command(strategy, cells=cells, games=games, budget=budget, family=family,
                           box=box, seed=seed, jobs=jobs, method=method, out=out,
                           server=_default_server(server), turn_timeout=turn_timeout,
                           as_json=True, binary=binary)
    _check(strategy, to)
    code, printed, lines = _run(command, to)
    if code != 0:
        raise _failure(code, lines)
    try:
        return cast(HuntResult, json.loads(printed))
    except ValueError:
        raise HuntError(f"lowerbound hunt printed no JSON result: {printed[:200]!r}", code,
                        lines) from None


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="lowerbound-hunt",
        description="Hunt the polygon on which your strategy does worst: `lowerbound hunt "
                    "--exec` on `python -m lowerbound.bot STRATEGY --bridge`.",
        epilog="The strategy: MODULE:NAME or FILE.py:NAME, as lowerbound-bot takes it (see "
               "the README). The binary: --lowerbound PATH, else $LOWERBOUND_BIN, else "
               "lowerbound on the PATH. Exit status: the hunt's (0 a polygon found, 1 the "
               "hunt failed), 2 no binary or a strategy that does not load, 130 interrupted.")
    ap.add_argument("strategy", help="MODULE:NAME or FILE.py:NAME (NAME defaults to decide)")
    ap.add_argument("--lowerbound", metavar="PATH",
                    help="the lowerbound binary (default: $LOWERBOUND_BIN, else lowerbound on "
                         "the PATH)")
    ap.add_argument("--family", choices=["simple", "holes"],
                    help="simple polygons (the default) or polygons with holes")
    ap.add_argument("--cells", type=int, metavar="N",
                    help="the most cells a polygon may have (default 30)")
    ap.add_argument("--box", metavar="RxW", help="a box the polygon must fit in, e.g. 5x7")
    ap.add_argument("--games", type=int, metavar="N",
                    help="how many polygons to score, one game each (default 2000)")
    ap.add_argument("--budget", type=float, metavar="SECONDS",
                    help="stop after this many seconds even if games are left")
    ap.add_argument("--seed", type=int, metavar="N",
                    help="the same seed, games and jobs find the same polygon (default 0)")
    ap.add_argument("--jobs", type=int, metavar="N", help="hunts at once (default 1)")
    ap.add_argument("--method", choices=["local", "random"],
                    help="local search (the default) or random sampling only")
    ap.add_argument("--out", metavar="FILE",
                    help="write the worst polygon here as a MovingAI .map file")
    ap.add_argument("--server", default=os.environ.get("LOWERBOUND_SERVER") or None,
                    metavar="URL",
                    help="play the games there, and the worst again (default: "
                         "$LOWERBOUND_SERVER, else a server the hunt starts on loopback)")
    ap.add_argument("--turn-timeout", type=int, metavar="SECONDS",
                    help="how long the strategy may think about one turn (default 30)")
    ap.add_argument("--json", action="store_true", help="print the result object as JSON")
    return ap


def main(argv: Optional[List[str]] = None) -> int:
    """The console script: `lowerbound hunt`'s progress lines on standard error as they come,
    its summary (or `--json` result) on standard output, its exit status; 2 when there is
    no binary or the strategy does not load, 130 when interrupted."""
    args = _parser().parse_args(argv)
    try:
        command = hunt_command(args.strategy, cells=args.cells, games=args.games,
                               budget=args.budget, family=args.family, box=args.box,
                               seed=args.seed, jobs=args.jobs, method=args.method, out=args.out,
                               server=args.server, turn_timeout=args.turn_timeout,
                               as_json=args.json, binary=args.lowerbound)
        _check(args.strategy, sys.stderr)
        code, printed, _ = _run(command, sys.stderr)
    except BinaryNotFound as e:
        print(f"lowerbound-hunt: {e}", file=sys.stderr)
        return 2
    except HuntError:  # the strategy does not load: the loader said why
        return 2
    except KeyboardInterrupt:
        print("lowerbound-hunt: interrupted", file=sys.stderr)
        return 130
    sys.stdout.write(printed)
    sys.stdout.flush()
    return code


if __name__ == "__main__":
    sys.exit(main())
