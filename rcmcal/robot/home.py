"""The automatic home pose of a robot that declares none (a bare URDF, ``rcmcal mount``).

:func:`well_conditioned_home` draws candidates within the joint limits and keeps the first,
best conditioned first, that

1. breaks no placement rule (:func:`home_rejection`: no moving link below the mounting plane,
   the needle not aimed into the robot's column);
2. keeps the needle at least :data:`HOME_MIN_BASE_CLEARANCE_M` from the base plane and
   :data:`HOME_MIN_LINK_CLEARANCE_M` from the robot's own links (their capsules:
   :func:`rcmcal.robot.home_clearance.needle_clearance`);
3. plans both planes' default maneuvers with no joint travelling more than
   :data:`HOME_MAX_TRAVEL_RATIO` times the pivot's sweep (peak to peak) and none jumping more
   than a driver accepts at ``simulate``'s default frame count
   (:func:`rcmcal.robot.home_report.home_travel`).

The singularity measure that ranks them is the smallest singular value of the needle task
Jacobian (:func:`rcmcal.robot.home_report.task_conditioning`). A pose whose tip frame lies
along the world axes (so the planes are xz, yz, ...) is preferred when it keeps
:data:`HOME_ALIGNED_KEEP` of the best conditioning. Units: SI.
"""

from __future__ import annotations

import hashlib
import logging
import math
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from rcmcal.errors import ManeuverError, RcmcalError
from rcmcal.geometry.plane import derive_plane_specs
from rcmcal.robot.home_clearance import base_side, link_capsules, needle_clearance
from rcmcal.robot.home_report import home_travel, task_conditioning
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import DIRECTION_WEIGHT_M, Needle, solve_needle_pose
from rcmcal.robot.spec import RobotSpec

logger = logging.getLogger(__name__)

#: Random candidates tried by :func:`well_conditioned_home`, and the fraction of each joint
#: range (about its middle) they are drawn from, so the maneuver keeps room to move.
HOME_CANDIDATES = 400
HOME_RANGE_FRACTION = 0.6
HOME_SEED = 0
#: A home is rejected when its needle, mostly horizontal (direction's vertical part below
#: this), points toward the base's vertical axis within :data:`HOME_COLUMN_ANGLE_DEG`.
HOME_HORIZONTAL_NEEDLE = 0.7
HOME_COLUMN_ANGLE_DEG = 45.0
#: Least clearance (m) of the needle at home from the base plane (room for a table, a camera
#: or a trocar below it) and from the links' capsules (already as wide as the links).
HOME_MIN_BASE_CLEARANCE_M = 0.05
HOME_MIN_LINK_CLEARANCE_M = 0.01
#: Most peak-to-peak travel of a revolute joint over the pivot's, in a default maneuver (the
#: issue's bound is 2; the margin covers another sampling).
HOME_MAX_TRAVEL_RATIO = 1.75
#: An axis-aligned home is preferred when it keeps this fraction of the best conditioning; the
#: best :data:`HOME_ALIGNED_TRIES` candidates are tried in turn.
HOME_ALIGNED_KEEP = 0.5
HOME_ALIGNED_TRIES = 8
#: Ranked candidates checked for clearance and travel before the least bad one is taken.
HOME_TRAVEL_TRIES = 40
#: Homes remembered by :func:`well_conditioned_home` (a process resolves the same file often).
HOME_CACHE_SIZE = 64
_cache: dict[tuple, np.ndarray] = {}


def home_rejection(model: RobotModel, needle: Needle, q: np.ndarray) -> str | None:
    """The rule a home candidate breaks, or None: ``"below the mounting plane"`` (a moving
    link or the tip on the other side of the base's xy plane than the robot stands on),
    ``"pointing into the robot's column"`` (the needle aims at the base's vertical axis)."""
    pin_model, data = model.model, model.data
    pin.forwardKinematics(pin_model, data, model.pinocchio_q(q))
    pin.updateFramePlacements(pin_model, data)
    side = base_side(model)
    for fid, frame in enumerate(pin_model.frames):
        if frame.parentJoint > 0 and side * data.oMf[fid].translation[2] < -1e-9:
            return "below the mounting plane"
    state = needle.state(q)
    toward_axis = -state.tip[:2]
    horizontal = state.direction[:2]
    if (
        abs(state.direction[2]) < HOME_HORIZONTAL_NEEDLE
        and np.linalg.norm(toward_axis) > 1e-9
        and horizontal @ toward_axis
        > math.cos(math.radians(HOME_COLUMN_ANGLE_DEG))
        * np.linalg.norm(horizontal)
        * np.linalg.norm(toward_axis)
    ):
        return "pointing into the robot's column"
    return None


class HomeJudge:
    """Rules 2 and 3 of the module docstring, for candidate homes (the capsules built once);
    :attr:`worst` counts the candidates each rule passed over."""

    def __init__(
        self, model: RobotModel, needle: Needle, rcm_distance_m: float, needle_length_m: float
    ) -> None:
        self.model, self.needle = model, needle
        self.rcm_distance_m, self.needle_length_m = rcm_distance_m, needle_length_m
        self.capsules = link_capsules(model, needle)
        self.worst: dict[str, int] = {}

    def problem(self, q: np.ndarray) -> tuple[str | None, float]:
        """What is wrong with ``q`` (None: nothing) and its badness (the worst travel ratio
        over the bound, or the clearance missing, for the fallback)."""
        clearance = needle_clearance(
            self.model, self.needle, q, self.needle_length_m, self.capsules
        )
        if clearance.base_plane_m < HOME_MIN_BASE_CLEARANCE_M:
            return self._count(
                f"closer than {HOME_MIN_BASE_CLEARANCE_M * 1e3:g} mm to the base plane"
            )
        if clearance.links_m < HOME_MIN_LINK_CLEARANCE_M:
            return self._count(
                f"closer than {HOME_MIN_LINK_CLEARANCE_M * 1e3:g} mm to link {clearance.nearest_link}"
            )
        direction = self.needle.state(q).direction
        normals = {s.name: np.array(s.normal) for s in derive_plane_specs(direction)}
        travel = home_travel(self.needle, q, self.rcm_distance_m, normals).values()
        if not all(t.runs for t in travel):
            return self._count("a default maneuver fails or jumps")
        worst = max(t.worst_ratio for t in travel)
        if worst > HOME_MAX_TRAVEL_RATIO:
            return self._count("a joint travels too far", worst)
        return None, worst

    def _count(self, rule: str, badness: float = math.inf) -> tuple[str, float]:
        self.worst[rule] = self.worst.get(rule, 0) + 1
        return rule, badness


def _candidates(model: RobotModel, seed: int) -> list[np.ndarray]:
    lower = np.maximum(model.lower, -math.pi)
    upper = np.minimum(model.upper, math.pi)
    middle, half = 0.5 * (lower + upper), 0.5 * (upper - lower) * HOME_RANGE_FRACTION
    rng = np.random.default_rng(seed)
    candidates = [np.zeros(model.dof), middle]
    candidates += list(middle + half * rng.uniform(-1.0, 1.0, (HOME_CANDIDATES, model.dof)))
    return [q for q in candidates if not model.limit_violations(q)]


def well_conditioned_home(
    model: RobotModel,
    needle: Needle,
    seed: int = HOME_SEED,
    rcm_distance_m: float = RobotSpec.rcm_distance_m,
    needle_length_m: float = RobotSpec.needle_length_m,
) -> np.ndarray:
    """A home pose within the joint limits (module docstring): :data:`HOME_CANDIDATES` seeded
    random poses from the middle :data:`HOME_RANGE_FRACTION` of every range (continuous
    joints: +-pi), the zero pose and the middle, ranked by the task Jacobian's smallest
    singular value; the first that keeps the clearance and travel rules wins. When every
    candidate breaks a placement rule, the rules are waived with a warning; when none keeps
    clearance and travel, the one with the least travel is taken, with a warning. The result
    is remembered for the same description, parameter values, tip, needle and seed."""
    key = _cache_key(model, needle, seed, rcm_distance_m, needle_length_m)
    if key in _cache:
        return _cache[key].copy()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        home = _search(model, needle, seed, rcm_distance_m, needle_length_m)
    for warning in caught:  # shown to the caller; a home chosen with a warning is not kept
        warnings.warn_explicit(warning.message, warning.category, warning.filename, warning.lineno)
    if not caught:
        if len(_cache) >= HOME_CACHE_SIZE:
            _cache.pop(next(iter(_cache)))
        _cache[key] = home.copy()
    return home


def forget_homes() -> None:
    """Empty :func:`well_conditioned_home`'s memory (benchmarks time the search itself)."""
    _cache.clear()


def _cache_key(
    model: RobotModel, needle: Needle, seed: int, rcm_distance_m: float, needle_length_m: float
) -> tuple:
    text = hashlib.sha256(ET.tostring(model.root)).hexdigest()
    values = tuple(sorted(model.values.items()))
    limits = (tuple(model.lower), tuple(model.upper))
    axis = tuple(needle.axis)
    return (
        text,
        model.tip_frame,
        needle.tip_frame,
        values,
        limits,
        axis,
        seed,
        rcm_distance_m,
        needle_length_m,
    )


def _search(
    model: RobotModel, needle: Needle, seed: int, rcm_distance_m: float, needle_length_m: float
) -> np.ndarray:
    """:func:`well_conditioned_home` without its cache."""
    candidates = _candidates(model, seed)
    rejected: dict[str, int] = {}
    sensible = []
    for q in candidates:
        rule = home_rejection(model, needle, q)
        if rule is None:
            sensible.append(q)
        else:
            rejected[rule] = rejected.get(rule, 0) + 1
    if rejected:
        counts = ", ".join(f"{n} {rule}" for rule, n in rejected.items())
        logger.info(
            "home: %d of %d candidates rejected (%s)",
            sum(rejected.values()),
            len(candidates),
            counts,
        )
    if not sensible and candidates:
        warnings.warn(
            f"{model.source}: every home candidate is {', or '.join(rejected)}; "
            "choosing among them anyway (give a home pose)",
            stacklevel=2,
        )
    ranked = _ranked(needle, sensible or candidates)
    if not ranked or ranked[0][0] < 1e-6 * DIRECTION_WEIGHT_M:
        raise RcmcalError(
            f"{model.source}: found no pose where the needle can be moved in all 5 task "
            "directions (tip position and needle direction); give a home pose"
        )
    judge = HomeJudge(model, needle, rcm_distance_m, needle_length_m)
    chosen = _choose(model, needle, ranked, judge, bool(sensible))
    if judge.worst:
        counts = ", ".join(f"{n} {rule}" for rule, n in judge.worst.items())
        logger.info("home: candidates passed over for clearance or travel (%s)", counts)
    return chosen


def _choose(
    model: RobotModel,
    needle: Needle,
    ranked: list[tuple[float, np.ndarray]],
    judge: HomeJudge,
    sensible: bool,
) -> np.ndarray:
    """The first good candidate: an axis-aligned one among the best, else the best plain one,
    else the least bad."""
    best_score = ranked[0][0]
    tried: list[tuple[float, np.ndarray]] = []
    for score, q in ranked[:HOME_ALIGNED_TRIES]:
        if score < HOME_ALIGNED_KEEP * best_score:
            break
        aligned = _axis_aligned(model, needle, q)
        if (
            aligned is not None
            and task_conditioning(needle, aligned) >= HOME_ALIGNED_KEEP * best_score
            and (not sensible or home_rejection(model, needle, aligned) is None)
        ):
            problem, badness = judge.problem(aligned)
            if problem is None:
                return aligned
            tried.append((badness, aligned))
    for _, q in ranked[:HOME_TRAVEL_TRIES]:
        problem, badness = judge.problem(q)
        if problem is None:
            return q
        tried.append((badness, q))
    badness, q = min(tried, key=lambda t: t[0])
    warnings.warn(
        f"{model.source}: no home candidate keeps the needle {HOME_MIN_BASE_CLEARANCE_M * 1e3:g} "
        f"mm above the base plane, {HOME_MIN_LINK_CLEARANCE_M * 1e3:g} mm from the links and "
        f"every joint's travel within {HOME_MAX_TRAVEL_RATIO:g}x the pivot's; "
        "taking the least bad (give a home pose)",
        stacklevel=3,
    )
    return q


def _ranked(needle: Needle, candidates: list[np.ndarray]) -> list[tuple[float, np.ndarray]]:
    """The candidates with their task conditioning, best first."""
    scored = [(task_conditioning(needle, q), k) for k, q in enumerate(candidates)]
    return [(score, candidates[k]) for score, k in sorted(scored, key=lambda t: -t[0])]


def _snap_rotation(rotation: np.ndarray) -> np.ndarray | None:
    """The signed permutation matrix nearest to ``rotation`` (None when ambiguous)."""
    snapped = np.zeros((3, 3))
    used = set()
    for col in range(3):
        row = int(np.argmax(np.abs(rotation[:, col])))
        if row in used:
            return None
        used.add(row)
        snapped[row, col] = np.sign(rotation[row, col])
    return snapped if np.linalg.det(snapped) > 0 else None


def _axis_aligned(model: RobotModel, needle: Needle, q: np.ndarray) -> np.ndarray | None:
    """``q`` turned, tip in place, so the tip frame's axes lie along world axes: the working
    planes then get names (xz, yz, ...) and the tool's own axes lie in them."""
    pose = model.frame_pose(q, needle.frame_id)
    target = _snap_rotation(pose.rotation)
    if target is None:
        return None
    direction = target @ needle.axis
    try:
        aligned = solve_needle_pose(
            needle,
            pose.translation.copy(),
            direction,
            q,
            "the axis-aligned home",
            target if model.dof >= 6 else None,
        )
    except ManeuverError:
        return None
    return None if model.limit_violations(aligned) else aligned
