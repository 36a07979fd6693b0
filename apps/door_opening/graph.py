"""The door app's two graphs, as data: where each phase's success leads, and where a retryable failure may.

  OPEN    look -> localize -> approach -> pbvs -> over -> grasp -> unlatch -> pull -> release -> retract -> end
            grasp   missed  --(grasp budget: let go)-->  over
            unlatch slipped --(grasp budget: let go)-->  over
            pull    latched --(turn budget, the lever turned short)-->  unlatch

  CLOSE   close_approach -> close_grasp -> push -> close_release -> close_retract -> end
            close_grasp missed --(grasp budget: let go)-->  close_approach

Any other failure, or one whose budget is spent, leads to ``abort``: the arm
stops, lets go and backs off with kinematics only (``phases/abort.py``).
"""

from __future__ import annotations

from .machine import END, Graph, Retry
from .skills import ways

ABORT = "abort"


def _lever_turned_short(ctx) -> bool:
    """The lever may not have reached its unlock angle: worth turning again. One that was turned all
    the way, on a door that still does not move, is locked."""
    return ctx.turned < ctx.turn_plan - ctx.cfg.turn.agree


def _grasp_budget(cfg) -> int:
    return cfg.grasp.retries


def _turn_budget(cfg) -> int:
    return cfg.turn.retries


_REGRASP = Retry("over", "grasp", _grasp_budget, before=ways.let_go)

OPEN = Graph(
    start="look",
    next={"look": "localize", "localize": "approach", "approach": "pbvs", "pbvs": "over", "over": "grasp",
          "grasp": "unlatch", "unlatch": "pull", "pull": "release", "release": "retract", "retract": END},
    retry={"grasp": _REGRASP, "unlatch": _REGRASP,
           "pull": Retry("unlatch", "turn", _turn_budget, when=_lever_turned_short)},
)

CLOSE = Graph(
    start="close_approach",
    next={"close_approach": "close_grasp", "close_grasp": "push", "push": "close_release",
          "close_release": "close_retract", "close_retract": END},
    retry={"close_grasp": Retry("close_approach", "grasp", _grasp_budget, before=ways.let_go)},
)

OPEN_PHASES = tuple(OPEN.phases())
CLOSE_PHASES = tuple(CLOSE.phases())
