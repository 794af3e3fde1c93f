"""lowerbound: a client for the lowerbound game server (protocol v1).

    from lowerbound import Game

    with Game.create("http://127.0.0.1:8080", "grid/corridor-2@1", {"q": 6}) as game:
        while game.running:
            game.move(...)
    print(game.result()["ratio"])

The core (`Game` and its typed `GridGame`, `LineGame`, `RaysGame`, the errors, `GridMap`,
the JSON types of `lowerbound.protocol`) is standard library only. `lowerbound.bot` is the
`lowerbound-bot` console script, `lowerbound.hunt` the `lowerbound-hunt` console script and
its function `hunt` (the polygon a strategy does worst on, found by the `lowerbound` binary),
`lowerbound.ws` the WebSocket transport (extra `ws`) and `lowerbound.gym` the Gymnasium
environments (extra `gym`).
"""

from .client import (
    Game,
    GridGame,
    IllegalMove,
    JsonObject,
    LineGame,
    Moves,
    ProblemError,
    RaysGame,
    ServerUnreachable,
    Transport,
    __version__,
    fraction,
)
from .client import _call as _call  # the retrying request, for protocol checks

from .grid import DIRECTIONS, OPPOSITE, STEPS, Cell, GridMap, step
from .protocol import (
    CreatedGame,
    GameSnapshot,
    GameStatus,
    GridMoveReply,
    GridObservation,
    GridResult,
    GridSnapshot,
    LineMoveReply,
    LineObservation,
    LineResult,
    LineSnapshot,
    MoveReply,
    Observation,
    Ratio,
    RaysMoveReply,
    RaysResult,
    RaysSnapshot,
    ResignReply,
    Result,
)

__all__ = [
    "Game",
    "GridGame",
    "LineGame",
    "RaysGame",
    "ProblemError",
    "IllegalMove",
    "ServerUnreachable",
    "Transport",
    "JsonObject",
    "Moves",
    "fraction",
    "GridMap",
    "Cell",
    "DIRECTIONS",
    "STEPS",
    "OPPOSITE",
    "step",
    "GameStatus",
    "Observation",
    "GridObservation",
    "LineObservation",
    "MoveReply",
    "GridMoveReply",
    "LineMoveReply",
    "RaysMoveReply",
    "ResignReply",
    "Result",
    "GridResult",
    "LineResult",
    "RaysResult",
    "Ratio",
    "CreatedGame",
    "GameSnapshot",
    "GridSnapshot",
    "LineSnapshot",
    "RaysSnapshot",
    "__version__",
]
