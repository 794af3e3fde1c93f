"""Depth-first exploration of a grid adversary (thesis Algorithm 2.1), 2C - 2 moves.

    python3 dfs_grid.py [--server URL] [--adversary ID] [--param KEY=VALUE ...]

The robot's knowledge is rebuilt from the observations only (which cells were revealed free or
blocked, where the robot has been). The last line printed is the result summary as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import List, Optional, Tuple

try:
    from lowerbound import OPPOSITE, Cell, Game, GridMap, step
except ImportError:  # a checkout without `pip install -e ./clients/python`: use its source
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    from lowerbound import OPPOSITE, Cell, Game, GridMap, step

from lowerbound.bot import parse_params


def explore(game: Game, known: GridMap) -> None:
    """DFS with an explicit stack of (cell, direction it was entered by). Backtracking moves
    need no new information, so they go in one request with the next forward move."""
    stack: List[Tuple[Cell, Optional[str]]] = [(known.position, None)]
    pending = ""
    while game.running:
        cell, _ = stack[-1]
        forward = next((d for d in "ENSW" if known.is_fresh(step(cell, d))), None)
        if forward is not None:
            stack.append((step(cell, forward), forward))
            reply = game.move(pending + forward)
            pending = ""
            known.observe(reply["observation"])
            continue
        _, entered = stack.pop()
        if entered is None:
            break  # back at the start with nothing left: the game has ended
        pending += OPPOSITE[entered]
        if len(stack) == 1 or len(pending) == 4096:
            reply = game.move(pending)
            pending = ""
            known.observe(reply["observation"])


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--server", default=os.environ.get("LOWERBOUND_SERVER", "http://127.0.0.1:8080"))
    ap.add_argument("--adversary", default="grid/corridor-2@1")
    ap.add_argument("--param", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    game = Game.create(args.server, args.adversary, parse_params(args.param))
    known = GridMap.from_observation(game.observation or {})
    explore(game, known)
    result = game.result()
    print(f"game {game.id}: {result['status']} in {result['steps']} steps, OPT "
          f"{result['opt']['length']} (exact: {result['opt']['exact']}), ratio "
          f"{result['ratio']['num']}/{result['ratio']['den']}", file=sys.stderr)
    print(json.dumps({"game": game.id, "status": result["status"], "steps": result["steps"],
                      "ratio": result["ratio"], "opt": result["opt"]["length"],
                      "exact": result["opt"]["exact"]}))
    return 0 if result["status"] == "finished" else 1


if __name__ == "__main__":
    sys.exit(main())
