"""`lowerbound-bot`: a strategy over HTTP, and as the program of `lowerbound bridge --exec`."""

from __future__ import annotations

import io
import json
import shlex
import signal
import subprocess
import textwrap
from pathlib import Path
from typing import Any, Dict, List

import pytest

from lowerbound import Game, GridGame
from lowerbound.bot import Turn, load_strategy, main, parse_params, play_bridge

from conftest import EXAMPLES, bot_command, num_den, subprocess_env

DFS = f"{EXAMPLES / 'dfs_bot.py'}:DFS"

# A function strategy for a three-cell room: first a move into the wall (to see the problem
# turn), then the whole tour. Its prints go to standard error in bridge mode.
ROOM_BOT = textwrap.dedent('''
    seen = []

    def decide(turn):
        print("turn", turn.seq, "problem" if turn.problem else turn.status)
        seen.append(turn)
        if turn.first:
            assert turn.adversary == "grid/map@1" and turn.game
            return "N"
        assert turn.problem is not None and turn.problem["code"] == "illegal_move"
        assert turn.problem["reason"] == "blocked" and turn.observation["position"] == [0, 0]
        return "EEWW"
''')
ROOM = 'rows=["#####","#S..#","#####"]'


def run_bot(args: List[str], stdin: str = "", cwd: Path = EXAMPLES) -> "subprocess.CompletedProcess[str]":
    return subprocess.run(bot_command() + args, input=stdin, capture_output=True, text=True,
                          cwd=cwd, env=subprocess_env(), timeout=120)


def summary(stdout: str) -> Dict[str, Any]:
    parsed: Dict[str, Any] = json.loads(stdout.strip().splitlines()[-1])
    return parsed


def test_a_class_strategy_over_http_is_dfs(server: str) -> None:
    out = run_bot([DFS, "--server", server, "--adversary", "grid/corridor-2@1", "--param", "q=6"])
    assert out.returncode == 0, out.stderr
    s = summary(out.stdout)
    assert s["status"] == "finished" and s["adversary"] == "grid/corridor-2@1"
    result = GridGame(server, s["game"], "").result()
    # DFS: exactly 2C - 2 steps on the final polygon.
    assert s["steps"] == result["steps"] == 2 * (result["polygon"]["cells"] - 1)
    assert (s["ratio"]["num"], s["ratio"]["den"]) == num_den(result["ratio"])
    assert s["opt"] == result["opt"]["length"]


def test_a_module_in_the_working_directory_and_json(server: str) -> None:
    out = run_bot(["dfs_bot:DFS", "--server", server, "--adversary", "grid/map@1",
                   "--param", "map=empty-8-8", "--json"])
    assert out.returncode == 0, out.stderr
    result = summary(out.stdout)
    assert result["status"] == "finished" and result["polygon"]["cells"] == 64
    assert result["steps"] == 126 and result["opt"]["length"] == 64


def test_a_function_strategy_on_the_line(server: str) -> None:
    out = run_bot(["dfs_bot:doubling", "--server", server, "--adversary", "line/door@1"])
    assert out.returncode == 0, out.stderr
    s = summary(out.stdout)
    assert s["status"] == "finished" and s["commands"] > 10
    assert 8.99 < s["ratio"]["value"] < 9.0


def test_a_problem_turn_and_a_truncated_game(server: str, tmp_path: Path) -> None:
    (tmp_path / "roombot.py").write_text(ROOM_BOT)
    out = run_bot(["roombot", "--server", server, "--adversary", "grid/map@1", "--param", ROOM],
                  cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert summary(out.stdout)["steps"] == 4
    # stdout holds only the summary: the strategy's prints are on stdout in HTTP mode.
    assert "turn 0 running" in out.stdout and "turn 0 problem" in out.stdout
    truncated = run_bot([DFS, "--server", server, "--param", "q=6", "--max-steps", "5"])
    assert truncated.returncode == 1, truncated.stderr
    assert summary(truncated.stdout)["status"] == "truncated"
    assert summary(truncated.stdout)["steps"] == 5


def test_usage_errors(server: str, tmp_path: Path) -> None:
    missing = run_bot(["nosuchfile.py:decide", "--server", server])
    assert missing.returncode != 0 and "no file" in missing.stderr
    refused = run_bot([DFS, "--server", server, "--adversary", "grid/none@1"])
    assert refused.returncode == 2 and "adversary_not_found" in refused.stderr
    with pytest.raises(SystemExit):
        parse_params(["q"])
    assert parse_params(["q=6", "map=empty-8-8", 'rows=["S."]']) == {
        "q": 6, "map": "empty-8-8", "rows": ["S."]}


def test_check_loads_the_strategy_and_makes_one_player(tmp_path: Path) -> None:
    """`--check`: 0 when the strategy loads (a class is made once); a name that is not there
    is the loader's one line; a constructor that raises is the strategy's traceback."""
    (tmp_path / "ctorbot.py").write_text(textwrap.dedent('''
        class Broken:
            def __init__(self):
                raise RuntimeError("no map")

        NOT_A_STRATEGY = 3
    '''))
    ok = run_bot([DFS, "--check"])
    assert ok.returncode == 0 and ok.stdout.strip() == f"lowerbound-bot: {DFS} loads", ok.stderr
    for spec, said in [("nosuchmodule:decide", "lowerbound-bot: no module nosuchmodule in the "
                        "working directory or on the Python path"),
                       ("ctorbot:Missing", "lowerbound-bot: ctorbot has no Missing")]:
        out = run_bot([spec, "--check"], cwd=tmp_path)
        assert out.returncode != 0 and out.stderr.strip() == said, out.stderr
    broken = run_bot(["ctorbot:Broken", "--check"], cwd=tmp_path)
    assert broken.returncode == 3 and 'raise RuntimeError("no map")' in broken.stderr
    assert broken.stderr.splitlines()[-1] == ("lowerbound-bot: ctorbot:Broken: the strategy "
                                              "raised in Broken(): RuntimeError: no map")
    constant = run_bot(["ctorbot:NOT_A_STRATEGY", "--check"], cwd=tmp_path)
    assert constant.returncode == 3 and "is neither a function" in constant.stderr


def test_bridge_mode_answers_the_json_lines_it_is_given(server: str) -> None:
    """Plays a game by hand, feeding the bot the bridge's lines through a pipe."""
    game = GridGame.create(server, "grid/corridor-2@1", {"q": 4})
    proc = subprocess.Popen(bot_command() + [DFS, "--bridge"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=subprocess_env())
    assert proc.stdin is not None and proc.stdout is not None
    line = json.dumps(game.last_reply)
    turns = 0
    while game.running:
        proc.stdin.write(line + "\n")
        proc.stdin.flush()
        answer = json.loads(proc.stdout.readline())
        assert set(answer) == {"moves"} and answer["moves"] in ("N", "E", "S", "W")
        line = json.dumps(game.move(answer["moves"]))
        turns += 1
    proc.stdin.write(line + "\n")  # the final reply, then the end of input
    proc.stdin.close()
    assert proc.wait(timeout=30) == 0, proc.stderr.read() if proc.stderr else ""
    assert proc.stdout.read() == ""  # nothing answered to the final reply
    result = game.result()
    assert result["status"] == "finished" and result["steps"] == turns
    assert turns == 2 * (result["polygon"]["cells"] - 1)


def test_bridge_mode_in_process_keeps_prints_off_the_channel(tmp_path: Path) -> None:
    """play_bridge with a problem line: the strategy sees it; finish() gets the last turn."""

    class Bot:
        def __init__(self) -> None:
            self.turns: List[Turn] = []
            self.finished: List[Turn] = []

        def decide(self, turn: Turn) -> str:
            self.turns.append(turn)
            return "N" if turn.first else "E"

        def finish(self, turn: Turn) -> None:
            self.finished.append(turn)

    bot = Bot()
    created = {"id": "g1", "token": "t", "adversary": "grid/map@1", "params": {"rows": ["S."]},
               "status": "running", "seq": 0,
               "observation": {"position": [0, 0], "steps": 0, "revealed": []}}
    problem = {"problem": {"code": "illegal_move", "reason": "blocked", "seq": 0,
                           "game_status": "running",
                           "observation": {"position": [0, 0], "steps": 0, "revealed": []}}}
    final = {"seq": 1, "applied": 1, "status": "finished",
             "observation": {"position": [1, 0], "steps": 1, "revealed": []},
             "result": {"status": "finished", "steps": 1}}
    stdin = io.StringIO("\n".join(json.dumps(m) for m in (created, problem, final)) + "\n")
    stdout = io.StringIO()
    answered = play_bridge(load_strategy_from(bot), stdin, stdout)
    assert answered == 2
    assert [json.loads(line) for line in stdout.getvalue().splitlines()] == [
        {"moves": "N"}, {"moves": "E"}]
    assert bot.turns[0].first and bot.turns[0].game == "g1" and bot.turns[0].seq == 0
    assert bot.turns[1].problem is not None and bot.turns[1].adversary == "grid/map@1"
    assert bot.turns[1].status == "running" and not bot.turns[1].first
    assert len(bot.finished) == 1 and bot.finished[0].result == {"status": "finished", "steps": 1}


def load_strategy_from(target: Any) -> Any:
    from lowerbound.bot import Player
    return lambda: Player(target)


def test_bridge_mode_redirects_prints(tmp_path: Path, server: str) -> None:
    (tmp_path / "roombot.py").write_text(ROOM_BOT)
    game = GridGame.create(server, "grid/map@1", {"rows": ["#####", "#S..#", "#####"]})
    proc = subprocess.Popen(bot_command() + ["roombot:decide", "--bridge"], cwd=tmp_path,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=subprocess_env())
    assert proc.stdin is not None and proc.stdout is not None and proc.stderr is not None
    proc.stdin.write(json.dumps(game.last_reply) + "\n")
    proc.stdin.flush()
    first = json.loads(proc.stdout.readline())
    assert first == {"moves": "N"}
    from lowerbound import IllegalMove
    with pytest.raises(IllegalMove) as info:
        game.move(first["moves"])
    proc.stdin.write(json.dumps({"problem": info.value.problem}) + "\n")
    proc.stdin.flush()
    second = json.loads(proc.stdout.readline())
    assert second == {"moves": "EEWW"}
    final = game.move(second["moves"])
    proc.stdin.write(json.dumps(final) + "\n")
    proc.stdin.close()
    assert proc.wait(timeout=30) == 0
    assert proc.stdout.read() == ""
    assert "turn 0 running" in proc.stderr.read()
    assert game.result()["steps"] == 4


def test_under_lowerbound_bridge_exec(binary: Path, server: str) -> None:
    command = " ".join(shlex.quote(part) for part in bot_command() + [DFS, "--bridge"])
    out = subprocess.run([str(binary), "bridge", "--server", server, "--exec", command,
                          "--adversary", "grid/corridor-2@1", "--param", "q=6", "--json"],
                         capture_output=True, text=True, timeout=120, env=subprocess_env())
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["status"] == "finished"
    assert result["steps"] == 2 * (result["polygon"]["cells"] - 1)
    assert num_den(result["ratio"]) == (32, 17)


def test_main_in_process_over_http(server: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([DFS, "--server", server, "--adversary", "grid/map@1",
                 "--param", ROOM]) == 0
    s = summary(capsys.readouterr().out)
    assert s["steps"] == 4 and (s["ratio"]["num"], s["ratio"]["den"]) == (1, 1)
    make = load_strategy(DFS)
    assert make() is not make()  # one instance per game


WALL_BOT = textwrap.dedent('''
    def decide(turn):
        return "N"   # always into the wall north of the start
''')

RAISING_BOT = textwrap.dedent('''
    def helper(turn):
        raise ValueError("no idea at seq %d" % turn.seq)

    def decide(turn):
        if turn.first:
            return "E"
        return helper(turn)
''')

WRONG_BOT = textwrap.dedent('''
    def decide(turn):
        return 42
''')

SLEEPY_BOT = textwrap.dedent('''
    import sys, time

    def decide(turn):
        if turn.first:
            return "E"
        print("game", turn.game, file=sys.stderr, flush=True)
        time.sleep(120)
''')


def game_of(stderr: str) -> str:
    """The game id a one-line error names."""
    line = [ln for ln in stderr.splitlines() if ln.startswith("lowerbound-bot: game ")][-1]
    return line.split()[2].rstrip(":")


@pytest.mark.resign
def test_illegal_moves_stop_the_bot_after_20_in_one_line(server: str, tmp_path: Path) -> None:
    (tmp_path / "wallbot.py").write_text(WALL_BOT)
    out = run_bot(["wallbot", "--server", server, "--adversary", "grid/map@1", "--param", ROOM],
                  cwd=tmp_path)
    assert out.returncode == 3, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    game = game_of(out.stderr)
    assert "20 illegal moves in a row, the last: move 0 (N) is illegal" in lines[0]
    # Left running, and the message says how to resume it: the id and the token.
    token = lines[0].split(f"{game!r}, ")[1].split("'")[1]
    again = GridGame.resume(server, game, token)
    assert again.running and again.seq == 0
    assert again.resign() is not None
    # --max-illegal-moves changes the limit.
    out = run_bot(["wallbot", "--server", server, "--adversary", "grid/map@1", "--param", ROOM,
                   "--max-illegal-moves", "3"], cwd=tmp_path)
    assert out.returncode == 3 and "3 illegal moves in a row" in out.stderr
    GridGame.resume(server, game_of(out.stderr), out.stderr.split("', '")[-1].split("'")[0]
                    ).resign()


@pytest.mark.resign
def test_a_strategy_that_raises_shows_its_traceback_and_resigns(server: str,
                                                                tmp_path: Path) -> None:
    (tmp_path / "raisebot.py").write_text(RAISING_BOT)
    out = run_bot(["raisebot", "--server", server, "--adversary", "grid/map@1", "--param", ROOM],
                  cwd=tmp_path)
    assert out.returncode == 3, out.stderr
    assert out.stderr.startswith("Traceback (most recent call last):"), out.stderr
    # The strategy's frames only: its decide and helper, none of the bot's.
    assert "raisebot.py\", line 8, in decide" in out.stderr
    assert "raisebot.py\", line 3, in helper" in out.stderr
    assert "lowerbound/bot.py" not in out.stderr and "During handling" not in out.stderr
    assert "ValueError: no idea at seq 1" in out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert last.endswith("; the game was resigned") and "ValueError" in last
    assert GridGame(server, game_of(out.stderr), "").snapshot()["status"] == "resigned"


@pytest.mark.resign
def test_a_strategy_that_returns_no_moves_is_one_line(server: str, tmp_path: Path) -> None:
    (tmp_path / "wrongbot.py").write_text(WRONG_BOT)
    out = run_bot(["wrongbot", "--server", server, "--adversary", "grid/map@1", "--param", ROOM],
                  cwd=tmp_path)
    assert out.returncode == 3, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "the strategy returned 42 at seq 0" in lines[0], out.stderr
    assert GridGame(server, game_of(out.stderr), "").snapshot()["status"] == "resigned"


@pytest.mark.resign
def test_an_interrupted_bot_resigns_its_game(server: str, tmp_path: Path) -> None:
    (tmp_path / "sleepybot.py").write_text(SLEEPY_BOT)
    proc = subprocess.Popen(bot_command() + ["sleepybot", "--server", server, "--adversary",
                                             "grid/map@1", "--param", ROOM],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=subprocess_env())
    assert proc.stderr is not None
    line = proc.stderr.readline()
    assert line.startswith("game "), line
    game = line.split()[1]
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 130
    rest = proc.stderr.read()
    assert f"lowerbound-bot: game {game}: interrupted; the game was resigned" in rest, rest
    assert "Traceback" not in rest
    snap = GridGame(server, game, "").snapshot()
    assert snap["status"] == "resigned" and snap["steps"] == 1


MEDDLING_BOT = textwrap.dedent('''
    import os
    from lowerbound import Game

    def decide(turn):
        if turn.first:  # another client moves the game first: this seq is now stale
            Game(os.environ["LOWERBOUND_SERVER"], turn.game, turn.message["token"]).move("EW")
        return "E"
''')


def test_a_refusal_mid_game_names_the_game_and_its_token(server: str, tmp_path: Path) -> None:
    """A move the server refuses otherwise than as illegal ends the bot with exit 2 and one
    line naming the game, the game left running with the token to resume it."""
    (tmp_path / "meddler.py").write_text(MEDDLING_BOT)
    out = subprocess.run(bot_command() + ["meddler", "--adversary", "grid/map@1", "--param", ROOM],
                         capture_output=True, text=True, cwd=tmp_path, timeout=120,
                         env={**subprocess_env(), "LOWERBOUND_SERVER": server})
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    game = game_of(out.stderr)
    assert lines[0].startswith(f"lowerbound-bot: game {game}: 409 seq_mismatch: ")
    token = lines[0].split(f"{game!r}, ")[1].split("'")[1]
    resumed = GridGame.resume(server, game, token)
    assert resumed.running and resumed.seq == 1
    resumed.move("EEWW")
    assert resumed.status == "finished"
