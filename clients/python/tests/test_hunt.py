"""`lowerbound-hunt`: `lowerbound hunt --exec` on a strategy class of one's own, through the
bridge; the console script and the function `lowerbound.hunt.hunt`."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import textwrap
from fractions import Fraction
from pathlib import Path
from typing import Dict, List, Optional, Tuple, cast

import pytest

from lowerbound.hunt import (BinaryNotFound, HuntError, HuntGame, HuntResult, bridge_command,
                             find_binary, hunt)

from conftest import fraction_of, subprocess_env

# The README's strategy class: depth-first search, 2C - 2 steps on a polygon of C cells. Its
# print at the end of each game goes to standard error (bridge mode), and through the hunt.
DFS_BOT = textwrap.dedent('''
    from lowerbound import GridMap, Moves, OPPOSITE, step
    from lowerbound.bot import Turn


    class DFS:
        def __init__(self) -> None:
            self.known = GridMap()
            self.trail: list[str] = []

        def decide(self, turn: Turn) -> Moves:
            self.known.observe(turn.observation)
            here = self.known.position
            ahead = [d for d in "ENSW" if self.known.is_fresh(step(here, d))]
            if ahead:
                self.trail.append(ahead[0])
                return ahead[0]
            return OPPOSITE[self.trail.pop()]

        def finish(self, turn: Turn) -> None:
            print("dfs:", len(self.known.visited), "cells visited")
''')

SMALL = ["--cells", "12", "--games", "20", "--seed", "1"]

#: The small hunt's run of the console script, and its result.
SmallHunt = Tuple["subprocess.CompletedProcess[str]", HuntResult]


def hunt_script() -> List[str]:
    """The installed `lowerbound-hunt` script, or the module when the kit is not installed."""
    script = Path(sys.executable).parent / "lowerbound-hunt"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "lowerbound.hunt"]


def hunt_env(**changes: Optional[str]) -> Dict[str, str]:
    """The children's environment without a `LOWERBOUND_SERVER` of the caller's (the hunts
    here start their own server), with `changes` (None removes the variable)."""
    env = subprocess_env()
    env.pop("LOWERBOUND_SERVER", None)
    for key, value in changes.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return env


def run_hunt(args: List[str], cwd: Path,
             env: Optional[Dict[str, str]] = None) -> "subprocess.CompletedProcess[str]":
    return subprocess.run(hunt_script() + args, capture_output=True, text=True, cwd=cwd,
                          env=env or hunt_env(), timeout=120, stdin=subprocess.DEVNULL)


def check_dfs(result: HuntResult) -> None:
    """A worst polygon of the DFS class: its steps are DFS's, its ratio steps over OPT; the
    keys are the `TypedDict`'s, no more, no fewer."""
    assert set(result) == set(HuntResult.__annotations__), result
    assert result["family"] == "simple" and result["method"] == "local"
    assert 1 <= result["cells"] <= 12 and result["steps"] == 2 * result["cells"] - 2
    assert result["opt"] >= result["cells"]
    assert fraction_of(result["ratio"]) == Fraction(result["steps"], result["opt"])
    assert sum(row.count(".") + row.count("S") for row in result["rows"]) == result["cells"]


@pytest.fixture(scope="module")
def bots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory of one's own with `mybot.py` (the class `DFS`) in it."""
    directory = tmp_path_factory.mktemp("bots")
    (directory / "mybot.py").write_text(DFS_BOT)
    return directory


@pytest.fixture(scope="module")
def small_hunt(binary: Path, bots: Path) -> SmallHunt:
    """`lowerbound-hunt mybot:DFS --cells 12 --games 20 --seed 1 --json`, from `bots`."""
    out = run_hunt(["mybot:DFS", *SMALL, "--json", "--lowerbound", str(binary)], cwd=bots)
    assert out.returncode == 0, out.stderr
    return out, cast(HuntResult, json.loads(out.stdout))


def test_the_console_script_hunts_a_class_of_one_s_own(small_hunt: SmallHunt) -> None:
    out, result = small_hunt
    check_dfs(result)
    assert result["games"] == 20 and result["seed"] == 1 and result["game"] is None
    assert "lowerbound.bot mybot:DFS --bridge" in result["strategy"]
    # The standard error of the binary (its progress lines, one a second) and of the
    # strategy's runs comes through as it is.
    progress = [line for line in out.stderr.splitlines() if line.startswith("hunt ")]
    assert all("mybot:DFS --bridge simple <= 12 cells: " in line for line in progress)
    assert "dfs: " in out.stderr and "cells visited\n" in out.stderr


def test_the_function_finds_the_same_polygon(small_hunt: SmallHunt, binary: Path,
                                            bots: Path, monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(bots)
    monkeypatch.delenv("LOWERBOUND_SERVER", raising=False)
    result = hunt("mybot:DFS", cells=12, games=20, seed=1, binary=binary)
    check_dfs(result)
    # The same seed and games: the same polygon, the same result (the program's name aside:
    # the console script's interpreter may be called python3, this one python).
    found = small_hunt[1]
    assert result["rows"] == found["rows"]
    assert {k: v for k, v in result.items() if k != "strategy"} == {
        k: v for k, v in found.items() if k != "strategy"}
    assert "cells visited\n" in capsys.readouterr().err  # the strategy's prints, on sys.stderr


def test_a_file_from_elsewhere_the_summary_and_the_map(binary: Path, tmp_path: Path) -> None:
    """`FILE.py:NAME` in a directory whose name needs quoting, the hunt run from another
    directory; without --json the binary's summary; --out writes the polygon."""
    directory = tmp_path / "it's my bots"
    directory.mkdir()
    (directory / "dfs bot.py").write_text(DFS_BOT)
    (tmp_path / "run").mkdir()
    out = run_hunt([f"../{directory.name}/dfs bot.py:DFS", "--cells", "8", "--games", "3",
                    "--out", "worst.map", "--lowerbound", str(binary)], cwd=tmp_path / "run")
    assert out.returncode == 0, out.stderr
    assert ": 3 games, worst " in out.stdout and " steps, OPT " in out.stdout
    assert (tmp_path / "run" / "worst.map").read_text().startswith("type octile")


def test_on_a_server_the_worst_is_played_again(binary: Path, server: str, bots: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """`$LOWERBOUND_SERVER` is the default server: the games are played there, and the
    worst again, its game in the result."""
    monkeypatch.chdir(bots)
    monkeypatch.setenv("LOWERBOUND_SERVER", server)
    result = hunt("mybot:DFS", cells=8, games=3, binary=binary)
    check_dfs(result)
    game = result["game"]
    assert game is not None and set(game) == set(HuntGame.__annotations__), game
    assert fraction_of(game["ratio"]) == fraction_of(result["ratio"])
    assert game["picture"] == f"{server}/v1/games/{game['id']}/picture.svg"


def test_a_strategy_that_is_not_there_fails_at_once(binary: Path, bots: Path) -> None:
    for strategy, said in [("mybot:DFSS", "lowerbound-bot: mybot has no DFSS"),
                           ("mybots:DFS", "lowerbound-bot: no module mybots"),
                           ("nobot.py:DFS", "lowerbound-bot: no file")]:
        out = run_hunt([strategy, *SMALL, "--lowerbound", str(binary)], cwd=bots)
        assert out.returncode == 2, out.stderr
        assert said in out.stderr and "Traceback" not in out.stderr, out.stderr
        assert not any(line.startswith("hunt ") for line in out.stderr.splitlines())
        assert out.stdout == ""


def test_the_function_raises_the_loader_s_line(binary: Path, bots: Path,
                                              monkeypatch: pytest.MonkeyPatch,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(bots)
    with pytest.raises(HuntError, match="^lowerbound-bot: mybot has no DFSS$"):
        hunt("mybot:DFSS", cells=12, games=20, binary=binary)
    assert "mybot has no DFSS" in capsys.readouterr().err


def test_a_missing_binary_is_one_line(bots: Path, tmp_path: Path) -> None:
    # Nowhere: no --lowerbound, no LOWERBOUND_BIN, not on the PATH (an empty directory).
    out = run_hunt(["mybot:DFS", *SMALL], cwd=bots,
                   env=hunt_env(LOWERBOUND_BIN=None, PATH=str(tmp_path)))
    assert out.returncode == 2 and out.stdout == ""
    assert len(out.stderr.splitlines()) == 1, out.stderr
    assert out.stderr.startswith("lowerbound-hunt: no lowerbound binary on the PATH: ")
    assert "--lowerbound PATH" in out.stderr and "LOWERBOUND_BIN" in out.stderr
    # Named, but not there.
    for args, env in [(["--lowerbound", str(tmp_path / "none")], hunt_env()),
                      ([], hunt_env(LOWERBOUND_BIN=str(tmp_path / "none")))]:
        out = run_hunt(["mybot:DFS", *SMALL, *args], cwd=bots, env=env)
        assert out.returncode == 2 and len(out.stderr.splitlines()) == 1, out.stderr
        assert f"no lowerbound binary at {tmp_path / 'none'}" in out.stderr
    with pytest.raises(BinaryNotFound, match="LOWERBOUND_BIN"):
        find_binary(tmp_path / "none")


def test_the_bridge_command_is_quoted_for_the_shell(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert shlex.split(bridge_command("mybot:DFS")) == [
        sys.executable, "-m", "lowerbound.bot", "mybot:DFS", "--bridge"]
    # A file is made absolute, so that the command works from any directory.
    name = "it's a bot.py"
    assert shlex.split(bridge_command(name)) == [
        sys.executable, "-m", "lowerbound.bot", f"{tmp_path.resolve() / name}:decide", "--bridge"]
