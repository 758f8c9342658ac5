"""The uncertainty budget of an RCM result and the guard-banded decision (numpy only).

- :mod:`rcmcal.uncertainty.budget`: components in mm and degrees, combined by the GUM's root
  sum of squares into the standard uncertainty ``u``, expanded to ``U = k u`` (``k = 2``);
- :mod:`rcmcal.uncertainty.propagate`: linearised propagation of input sigmas through any
  function (the camera intrinsics through the plane mapping) and the scale components;
- :mod:`rcmcal.uncertainty.decision`: ISO 14253-1's conformity rule: within, out, or
  undecided (this measurement cannot tell), with what would decide it;
- :mod:`rcmcal.uncertainty.face_size`: which hub-face rows the observer reads, and the
  shoulder bias that follows (the measurement's and the prediction's one rule);
- :mod:`rcmcal.uncertainty.predict`: the budget predicted before the robot moves.
"""

from rcmcal.uncertainty.budget import COVERAGE_FACTOR, Budget, Component
from rcmcal.uncertainty.decision import (
    DECISION_RULES,
    Decision,
    PlaneDecision,
    decide,
    decide_plane,
)

__all__ = [
    "COVERAGE_FACTOR",
    "DECISION_RULES",
    "Budget",
    "Component",
    "Decision",
    "PlaneDecision",
    "decide",
    "decide_plane",
]
