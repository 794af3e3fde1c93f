"""`lowerbound-bot`: a strategy over HTTP, and as the program of `lowerbound bridge --exec`."""

from __future__ import annotations

import io
import json
import shlex
import subprocess
import textwrap
from pathlib import Path
from typing import Any, Dict, List

import pytest

from lowerbound import Game
from lowerbound.bot import Turn, load_strategy, main, parse_params, play_bridge

from conftest import EXAMPLES, bot_command, subprocess_env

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
    result = Game(server, s["game"], "").result()
    # DFS: exactly 2C - 2 steps on the final polygon.
    assert s["steps"] == result["steps"] == 2 * (result["polygon"]["cells"] - 1)
    assert (s["ratio"]["num"], s["ratio"]["den"]) == (result["ratio"]["num"], result["ratio"]["den"])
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


def test_bridge_mode_answers_the_json_lines_it_is_given(server: str) -> None:
    """Plays a game by hand, feeding the bot the bridge's lines through a pipe."""
    game = Game.create(server, "grid/corridor-2@1", {"q": 4})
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
    game = Game.create(server, "grid/map@1", {"rows": ["#####", "#S..#", "#####"]})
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
    assert (result["ratio"]["num"], result["ratio"]["den"]) == (32, 17)


def test_main_in_process_over_http(server: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([DFS, "--server", server, "--adversary", "grid/map@1",
                 "--param", ROOM]) == 0
    s = summary(capsys.readouterr().out)
    assert s["steps"] == 4 and (s["ratio"]["num"], s["ratio"]["den"]) == (1, 1)
    make = load_strategy(DFS)
    assert make() is not make()  # one instance per game
