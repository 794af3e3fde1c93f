"""Strategies for `lowerbound-bot`: depth-first search on a grid, doubling on a line.

    lowerbound-bot examples/dfs_bot.py:DFS --adversary grid/corridor-2@1 --param q=6
    lowerbound-bot examples/dfs_bot.py:doubling --adversary line/door@1
    lowerbound bridge --exec "lowerbound-bot examples/dfs_bot.py:DFS --bridge" \\
        --adversary grid/corridor-2@1 --param q=6

`DFS` is a class: lowerbound-bot makes one instance per game and calls `decide` each turn.
`doubling` is a function: it keeps no state, the turn's `seq` says which command is next.
"""

from __future__ import annotations

from typing import Dict, List, Optional

from lowerbound import OPPOSITE, GridMap, Moves, step
from lowerbound.bot import Turn


class DFS:
    """Thesis Algorithm 2.1: go to a free unvisited neighbour (E N S W), else walk back the
    way the robot came. Exactly 2C - 2 steps on a polygon of C cells."""

    def __init__(self) -> None:
        self.known: Optional[GridMap] = None
        self.trail: List[str] = []  # the forward moves that led here

    def decide(self, turn: Turn) -> Moves:
        if turn.problem is not None:  # DFS never walks into a wall
            raise RuntimeError("illegal move: " + str(turn.problem.get("detail")))
        if self.known is None:
            self.known = GridMap()
        self.known.observe(turn.observation)
        here = self.known.position
        forward = next((d for d in "ENSW" if self.known.is_fresh(step(here, d))), None)
        if forward is not None:
            self.trail.append(forward)
            return forward
        return OPPOSITE[self.trail.pop()]

    def finish(self, turn: Turn) -> None:
        """Called once with the last turn (the reply that ended the game)."""


def doubling(turn: Turn) -> Moves:
    """Turn points 1, -2, 4, -8, ...: command i (0-based) is a move of length 1, then
    3 * 2^(i-1), alternating + and -."""
    i = turn.seq
    command: Dict[str, str] = ({"dir": "+", "length": "1"} if i == 0 else
                               {"dir": "-" if i % 2 else "+", "length": str(3 * 2 ** (i - 1))})
    return [command]
