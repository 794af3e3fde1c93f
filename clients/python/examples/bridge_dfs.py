#!/usr/bin/env python3
"""A grid strategy for `lowerbound bridge --exec`: depth-first search, standard library only.

The bridge writes one JSON line per turn (the creation reply, then each move reply, or
{"problem": ...} after an illegal move); this bot answers one line of moves.

    lowerbound bridge --exec "python3 clients/python/examples/bridge_dfs.py" \
        --adversary grid/corridor-2@1 --param q=10
"""
import json
import sys

STEP = {"N": (0, 1), "E": (1, 0), "S": (0, -1), "W": (-1, 0)}
BACK = {"N": "S", "E": "W", "S": "N", "W": "E"}

free: set[tuple[int, int]] = set()
visited: set[tuple[int, int]] = set()
trail: list[str] = []  # the moves that led here, to walk back
for line in sys.stdin:
    turn = json.loads(line)
    if "problem" in turn:  # cannot happen for DFS; say why and stop
        sys.exit("illegal move: " + turn["problem"]["detail"])
    obs = turn["observation"]
    for r in obs["revealed"]:
        if r["free"]:
            free.add(tuple(r["cell"]))
    x, y = pos = tuple(obs["position"])
    visited.add(pos)
    if turn["status"] != "running":
        break
    ahead = [d for d in "NESW" if (x + STEP[d][0], y + STEP[d][1]) in free - visited]
    move = ahead[0] if ahead else BACK[trail.pop()]
    if ahead:
        trail.append(move)
    print(move, flush=True)
