"""lowerbound: a client for the lowerbound game server (protocol v1).

    from lowerbound import Game

    game = Game.create("http://127.0.0.1:8080", "grid/corridor-2@1", {"q": 6})
    while game.running:
        game.move(...)
    print(game.result()["ratio"])

The core (`Game`, the errors, `GridMap`) is standard library only. `lowerbound.bot` is the
`lowerbound-bot` console script, `lowerbound.ws` the WebSocket transport (extra `ws`) and
`lowerbound.gym` the Gymnasium environments (extra `gym`).
"""

from .client import (
    Game,
    IllegalMove,
    JsonObject,
    Moves,
    ProblemError,
    ServerUnreachable,
    Transport,
    __version__,
)
from .client import _call as _call  # the retrying request, for protocol checks

from .grid import DIRECTIONS, OPPOSITE, STEPS, Cell, GridMap, step

__all__ = [
    "Game",
    "ProblemError",
    "IllegalMove",
    "ServerUnreachable",
    "Transport",
    "JsonObject",
    "Moves",
    "GridMap",
    "Cell",
    "DIRECTIONS",
    "STEPS",
    "OPPOSITE",
    "step",
    "__version__",
]
