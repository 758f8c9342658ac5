"""Maneuvers and plane analyzers shared by software model: one bounded LRU cache.

A maneuver is a pure function of the software parameter values, the RCM distance, the plane
and the maneuver settings, so a cached one is the one the controller would compute; an
analyzer (:class:`~rcmcal.analysis.analyzer.PlaneAnalyzer`) keeps its maneuvers and its
sensitivity at the software model. One cache serves one robot setup (its home pose and needle
are not in the key). Whoever runs many calibrations of one setup passes one cache to each
(:func:`rcmcal.calibration.run_calibration`'s ``cache``): the study, whose samples all start
from the nominal model, so its maneuvers and first update are solved once per worker.
:data:`NO_CACHE` keeps nothing: every call computes.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

import numpy as np

from rcmcal.analysis.analyzer import AnalysisSettings, PlaneAnalyzer
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import Maneuver, RcmController
from rcmcal.robot.setup import RobotSetup

#: Entries (maneuvers and analyzers together) a study worker keeps: its memory stays bounded.
MANEUVER_CACHE_SIZE = 256

T = TypeVar("T")


class ManeuverCache:
    """The maneuvers and analyzers of one setup, by software model (least recently used out
    first, beyond ``size`` entries; 0: nothing kept)."""

    def __init__(self, size: int = MANEUVER_CACHE_SIZE) -> None:
        self.size = size
        self._entries: OrderedDict[Hashable, Any] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def maneuver(
        self,
        controller: RcmController,
        plane_name: str,
        normal: np.ndarray | tuple[float, float, float],
        **settings: Any,
    ) -> Maneuver:
        """``controller.maneuver(plane_name, normal, **settings)``, computed once per software
        model (the controller's), RCM distance, plane and settings (these hashable, unless
        nothing is kept)."""
        if self.size <= 0:
            return controller.maneuver(plane_name, normal, **settings)
        key = (
            "maneuver",
            _values(controller.robot),
            controller.rcm_distance_m,
            plane_name,
            tuple(np.round(np.asarray(normal, float), 12)),
            # a setting left at its default (None) is the same maneuver as one not given
            tuple(sorted((k, v) for k, v in settings.items() if v is not None)),
        )
        return self._get(key, lambda: controller.maneuver(plane_name, normal, **settings))

    def analyzer(
        self,
        setup: RobotSetup,
        settings: AnalysisSettings,
        software: RobotModel | None = None,
    ) -> PlaneAnalyzer:
        """The analyzer of ``software`` (default: the setup's model) under ``settings``, its
        maneuvers from this cache: the nominal one keeps its sensitivity across calibrations."""
        if self.size <= 0:
            return PlaneAnalyzer(setup, settings, software)
        key = ("analyzer", _values(software or setup.model), settings)
        return self._get(key, lambda: PlaneAnalyzer(setup, settings, software, cache=self))

    def _get(self, key: Hashable, compute: Callable[[], T]) -> T:
        if key in self._entries:
            self._entries.move_to_end(key)
            return self._entries[key]
        value = self._entries[key] = compute()
        if len(self._entries) > self.size:
            self._entries.popitem(last=False)
        return value


def _values(model: RobotModel) -> tuple[tuple[str, float], ...]:
    """A software model's key: its parameter values (SI)."""
    return tuple(sorted(model.values.items()))


#: The cache that keeps nothing (one calibration: nothing to share).
NO_CACHE = ManeuverCache(size=0)
