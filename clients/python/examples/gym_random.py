"""A random legal policy in `lowerbound/Grid-v0`: the Gymnasium loop, and the certified ratio.

    pip install -e "./clients/python[gym]"
    python3 gym_random.py [--server URL] [--adversary ID] [--param KEY=VALUE ...] [--episodes N]

Each episode is a real game on the server. The policy picks uniformly among the moves the
action mask allows (never into a known-blocked cell) until the game ends; the server then
scores it: steps / OPT, exactly. The last line printed is a JSON summary of the episodes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any, Dict, List

import gymnasium
import numpy as np

import lowerbound.gym  # noqa: F401  (registers lowerbound/Grid-v0)
from lowerbound.bot import parse_params


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--server", default=os.environ.get("LOWERBOUND_SERVER", "http://127.0.0.1:8080"))
    ap.add_argument("--adversary", default="grid/corridor-2@1")
    ap.add_argument("--param", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    params = parse_params(args.param) or {"q": 4}
    env = gymnasium.make("lowerbound/Grid-v0", server=args.server, adversary=args.adversary,
                         params=params, radius=3)
    rng = np.random.default_rng(args.seed)
    episodes: List[Dict[str, Any]] = []
    for episode in range(args.episodes):
        obs, info = env.reset(seed=args.seed + episode)
        total, done = 0.0, False
        while not done:
            allowed = np.flatnonzero(info["action_mask"])
            obs, reward, terminated, truncated, info = env.step(int(rng.choice(allowed)))
            total += float(reward)
            done = terminated or truncated
        result = info["result"] or {}
        ratio = info["ratio"]
        print(f"episode {episode}: game {info['game']} {info['status']}, return {total:g}, "
              f"{result.get('steps')} steps against OPT {result.get('opt', {}).get('length')}: "
              f"ratio {ratio} = {float(ratio) if ratio is not None else None}", file=sys.stderr)
        episodes.append({"game": info["game"], "status": info["status"], "return": total,
                         "steps": result.get("steps"), "ratio": result.get("ratio")})
    env.close()
    print(json.dumps({"episodes": episodes}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
