"""The door app's phases, one per file; ``PHASES`` maps each name to its phase (see ``graph.py``)."""

from __future__ import annotations

from .approach import Approach
from .close import CloseApproach, CloseGrasp, CloseRelease, CloseRetract
from .grasp import Grasp, Over
from .localize import Localize
from .look import Look
from .pbvs import Pbvs
from .pull import Pull
from .push import Push
from .release import Release
from .retract import Retract
from .unlatch import Unlatch

PHASES = {p.name: p for p in (Look(), Localize(), Approach(), Pbvs(), Over(), Grasp(), Unlatch(), Pull(), Release(),
                               Retract(), CloseApproach(), CloseGrasp(), Push(), CloseRelease(), CloseRetract())}

__all__ = ["PHASES"]
