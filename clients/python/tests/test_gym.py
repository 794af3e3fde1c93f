"""The Gymnasium environments (extra `gym`) against the real server."""

from __future__ import annotations

import warnings
from fractions import Fraction
from typing import Any, Dict, List

import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra (gymnasium) is not installed")

import numpy as np
from gymnasium.utils.env_checker import check_env

import lowerbound.gym  # registers the environments
from lowerbound import Game
from lowerbound.gym import BLOCKED, FREE, START, UNKNOWN, VISITED, GridEnv, LineEnv


def play_randomly(env: Any, seed: int) -> Dict[str, Any]:
    """Random legal actions (by the action mask) to the end of the episode."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    steps, total, rewards = 0, 0.0, set()
    while True:
        allowed = np.flatnonzero(info["action_mask"])
        obs, reward, terminated, truncated, info = env.step(int(rng.choice(allowed)))
        assert env.observation_space.contains(obs)
        steps += 1
        total += float(reward)
        rewards.add(float(reward))
        if terminated or truncated:
            return {"steps": steps, "return": total, "rewards": rewards, "info": info,
                    "terminated": terminated, "truncated": truncated}


def test_the_grid_env_passes_the_checker(server: str) -> None:
    env = gymnasium.make("lowerbound/Grid-v0", server=server, adversary="grid/corridor-2@1",
                         params={"q": 6})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    messages = [str(w.message) for w in caught if "gymnasium" in str(w.filename)
                or "env_checker" in str(w.filename)]
    assert messages == []
    env.close()


def test_the_first_observation_codes_and_mask(server: str) -> None:
    env = GridEnv(server, "grid/corridor-2@1", {"q": 1}, radius=2, illegal_penalty=-5.0)
    obs, info = env.reset(seed=3)
    assert obs.shape == (5, 5) and obs.dtype == np.uint8
    r = 2
    assert obs[r, r] == START
    assert obs[r - 1, r] == BLOCKED and obs[r + 1, r] == BLOCKED  # north, south
    assert obs[r, r + 1] == FREE and obs[r, r - 1] == FREE        # east, west
    assert (obs == UNKNOWN).sum() == 25 - 5
    assert info["action_mask"].dtype == np.int8
    assert info["action_mask"].tolist() == [0, 1, 0, 1]
    game_id = info["game"]
    assert Game(server, game_id, "").replay()[0]["seed"] == 3  # reset's seed is the game's
    # North is known blocked: not sent, the penalty, nothing changes on the server.
    obs2, reward, terminated, truncated, info = env.step(0)
    assert (reward, terminated, truncated, info["illegal"]) == (-5.0, False, False, True)
    assert np.array_equal(obs, obs2)
    assert Game(server, game_id, "").snapshot()["seq"] == 0
    # East: one step, the window moves with the robot.
    obs3, reward, terminated, truncated, info = env.step(1)
    assert (reward, terminated, truncated, info["illegal"]) == (-1.0, False, False, False)
    assert info["position"] == (1, 0) and info["steps"] == 1
    assert obs3[r, r] == VISITED and obs3[r, r - 1] == START
    snap = Game(server, game_id, "").snapshot()
    assert snap["steps"] == 1 and snap["position"] == [1, 0]
    # The README's game: W, then E E (N is refused locally), then W W W E.
    for action in (3, 1, 1, 0, 3, 3, 3):
        obs, reward, terminated, truncated, info = env.step(action)
        assert not terminated
    obs, reward, terminated, truncated, info = env.step(1)
    assert terminated and not truncated and reward == -1.0
    assert info["game"] == game_id and info["status"] == "finished"
    result = info["result"]
    assert result["steps"] == 8 and info["ratio"] == Fraction(4, 3)
    assert (result["ratio"]["num"], result["ratio"]["den"]) == (4, 3)
    assert result["opt"]["length"] == 6 and result["bound"]["value"] == "4/3"
    with pytest.raises(RuntimeError):
        env.step(1)


def test_random_legal_play_matches_the_server_steps(server: str) -> None:
    env = gymnasium.make("lowerbound/Grid-v0", server=server, adversary="grid/corridor-2@1",
                         params={"q": 2}, radius=3)
    for seed in (0, 1):
        episode = play_randomly(env, seed)
        info = episode["info"]
        result = info["result"]
        assert result is not None and result["steps"] == episode["steps"]
        assert episode["return"] == -episode["steps"]
        assert episode["rewards"] == {-1.0}
        assert episode["terminated"] == (result["status"] == "finished")
        assert episode["truncated"] == (result["status"] == "truncated")
        assert info["ratio"] == Fraction(result["ratio"]["num"], result["ratio"]["den"])
        assert Game(server, info["game"], "").result() == result
    env.close()


def test_max_steps_truncates_with_a_certified_result(server: str) -> None:
    env = gymnasium.make("lowerbound/Grid-v0", server=server, params={"q": 6}, max_steps=5)
    obs, info = env.reset(seed=0)
    for i in range(5):
        obs, reward, terminated, truncated, info = env.step(1 if i % 2 == 0 else 3)
    assert truncated and not terminated
    assert info["status"] == "truncated" and info["result"]["status"] == "truncated"
    assert info["result"]["steps"] == 5


def test_refused_actions_count_toward_max_steps(server: str) -> None:
    env = GridEnv(server, params={"q": 6}, max_steps=3)
    env.reset(seed=0)
    results = [env.step(0) for _ in range(3)]  # north: blocked, never sent
    assert [r[3] for r in results] == [False, False, True]
    info = results[-1][4]
    # The server's game is still running (it saw no move): no result, the id to resume.
    assert info["result"] is None and info["status"] == "running"
    assert Game(server, info["game"], "").snapshot()["status"] == "running"


def test_reset_options_change_the_parameters(server: str) -> None:
    env = GridEnv(server, "grid/corridor-2@1", {"q": 6})
    env.reset(seed=0, options={"params": {"q": 2}})
    assert env.game is not None and env.game.params is not None and env.game.params["q"] == 2
    env.reset()
    assert env.game.params is not None and env.game.params["q"] == 6
    seed = Game(server, env.game.id, "").replay()[0]["seed"]
    assert isinstance(seed, int) and 0 <= seed < 2**31


def test_a_bigger_window_and_ansi(server: str) -> None:
    env = GridEnv(server, "grid/map@1", {"map": "empty-8-8"}, radius=8, render_mode="ansi")
    obs, info = env.reset(seed=0)
    assert obs.shape == (17, 17)
    # The start is the map's top-left free cell: the walls are north and west of it.
    assert obs[8, 8] == START and obs[7, 8] == BLOCKED and obs[8, 7] == BLOCKED
    assert obs[9, 8] == FREE and obs[8, 9] == FREE
    text = env.render()
    assert text is not None and "R" in text and "#" in text
    with pytest.raises(ValueError):
        GridEnv(server, render_mode="human")


def test_the_line_env_passes_the_checker_and_scores_doubling(server: str) -> None:
    env = gymnasium.make("lowerbound/Line-v0", server=server, adversary="line/door@1",
                         params={"horizon": "1024"})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    # The one remark: the action is a turn point in [-D, D], not normalised to [-1, 1].
    remarks = [str(w.message) for w in caught if "env_checker" in str(w.filename)]
    assert len(remarks) == 1 and "symmetric and normalized" in remarks[0], remarks
    obs, info = env.reset(seed=0)
    assert obs.tolist() == [0.0, 0.0]
    turn, k, total = 1.0, 0, 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(np.array([turn]))
        k += 1
        total += float(reward)
        assert obs.tolist() == [float(k), max(-1024.0, min(1024.0, turn))]  # clipped to D
        if terminated or truncated:
            break
        turn *= -2
    assert terminated and info["status"] == "finished"
    result = info["result"]
    ratio = Fraction(result["ratio"]["num"], result["ratio"]["den"])
    assert info["ratio"] == ratio and total == pytest.approx(-float(ratio))
    assert float(ratio) >= float(result["bound"]["finite"]) - 1e-6
    # The commands sent were the exact relative moves to the turn points.
    assert result["certificate"]["commands"][:3] == [
        {"dir": "+", "length": "1"}, {"dir": "-", "length": "3"}, {"dir": "+", "length": "6"}]


def test_the_line_env_rounds_to_exact_fractions(server: str) -> None:
    env = LineEnv(server, "line/door@1", {"horizon": "1024"}, max_denominator=1000)
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([0.1]))
    assert info["command"] == {"dir": "+", "length": "1/10"}
    obs, reward, terminated, truncated, info = env.step(np.array([0.1]))  # no move: refused
    assert info["command"] is None and reward == -1.0
    assert env.game is not None and env.game.seq == 1
    obs, reward, terminated, truncated, info = env.step(np.array([5000.0]))  # clipped to D
    assert info["command"] == {"dir": "+", "length": "10239/10"}


def test_the_rays_env(server: str) -> None:
    env = gymnasium.make("lowerbound/Line-v0", server=server, adversary="rays/star@1",
                         params={"rays": 3, "horizon": "4096"})
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*symmetric and normalized.*")
        check_env(env.unwrapped)
    assert env.action_space.shape == (2,)
    obs, info = env.reset(seed=0)
    depth, ray, total = 1.0, 0, 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(np.array([ray + 0.5, depth]))
        total += float(reward)
        assert info["command"]["ray"] == ray
        assert obs[1:].tolist() == [float(ray), depth]
        if terminated or truncated:
            break
        depth, ray = depth * 1.5, (ray + 1) % 3
    assert terminated
    result = info["result"]
    assert result["status"] == "finished" and total == pytest.approx(-float(info["ratio"]))
    assert float(info["ratio"]) >= float(result["bound"]["finite"]) - 1e-6


def test_only_line_and_rays_adversaries(server: str) -> None:
    with pytest.raises(ValueError):
        LineEnv(server, "grid/map@1")


def test_an_illegal_move_the_server_refuses_is_handled(server: str) -> None:
    """Should the environment send a move into a wall (here: it is made to forget the wall),
    the server's illegal_move applies nothing and the environment learns the wall."""
    env = GridEnv(server, "grid/corridor-2@1", {"q": 1}, radius=1, illegal_penalty=-3.0)
    obs, info = env.reset(seed=0)
    del env.known.known[(0, 1)]
    obs, reward, terminated, truncated, info = env.step(0)
    assert (reward, terminated, truncated, info["illegal"]) == (-3.0, False, False, True)
    assert obs[0, 1] == BLOCKED and info["action_mask"].tolist() == [0, 1, 0, 1]
    assert env.game is not None and env.game.seq == 0 and env.game.running
    obs, reward, terminated, truncated, info = env.step(1)
    assert reward == -1.0 and info["steps"] == 1
