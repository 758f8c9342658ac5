"""The diagnosis (issue 32): which parameter outside the instrument explains an error the
instrument cannot absorb, on a constructed sensitivity matrix and end to end on vendor arms
(a needle mounted with ``rcmcal mount``, a hidden 0.2 deg joint offset plus 1 mm on the
needle, the simulated cameras)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rcmcal.analysis.analyzer import AnalysisSettings, Tolerance, analyse
from rcmcal.analysis.protocol import Sensitivity, build_protocol
from rcmcal.analysis.protocol_io import dump_yaml
from rcmcal.calibration.diagnosis import rank_candidates
from rcmcal.calibration.diagnosis_groups import equivalents, plausible_size
from rcmcal.calibration.update import PlaneResidual
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot
from rcmcal.robot.spec import ArmAccuracy

ARMS = Path(__file__).parents[1] / "data" / "vendor_arms"
ROWS = (
    ("xz", "position_mm"),
    ("xz", "deviation_deg"),
    ("xy", "position_mm"),
    ("xy", "deviation_deg"),
)


class _Entry:
    def __init__(self, unit):
        self.unit = unit


class _Protocol:
    """The parts of a protocol the ranking reads: a constructed sensitivity matrix."""

    def __init__(self, columns: dict[str, list[float]], instrument: tuple[str, ...]):
        names = tuple(columns)
        self.sensitivity = Sensitivity(
            ROWS, names, tuple(tuple(columns[n][i] for n in names) for i in range(4))
        )
        self.tolerance = Tolerance(0.5, 1.0)
        self.instrument_parameters = instrument

    def display(self, name):
        return name

    def parameter(self, name):
        return _Entry("deg")


def test_ranking_on_a_constructed_sensitivity_matrix():
    """Three instrument columns leave one direction of four readings (xz position minus xy
    position) unexplained: every candidate with a component along it fits exactly (tied); the
    one that needs the smallest error comes first (whatever the columns' order), an absorbed one is not tied, and a pair of
    tied singles comes after them."""
    columns = {
        "needle.z": [1.0, 0.0, 1.0, 0.0],  # both positions alike
        "needle.x": [0.0, 3.7, 0.0, 0.0],  # the xz deviation
        "needle.y": [0.0, 0.0, 0.0, 3.7],  # the xy deviation
        "small": [0.3, 2.0, 0.1, 1.0],  # 0.2 along it
        "big": [2.0, 1.0, 0.4, -3.0],  # 1.6 along the unexplained direction
        "absorbed": [1.0, 5.0, 1.0, -2.0],  # none along it
    }
    protocol = _Protocol(columns, ("needle.z", "needle.x", "needle.y"))
    truth = 0.2 * np.array(columns["big"]) + 1.0 * np.array(columns["needle.x"])
    errors = {"xz": PlaneResidual(truth[0], truth[1]), "xy": PlaneResidual(truth[2], truth[3])}
    ranked = rank_candidates(protocol, errors, most=10)
    order = [c["parameters"] for c in ranked]
    assert order[:2] == [["big"], ["small"]]
    assert ranked[0]["sizes"]["big"] == pytest.approx(0.2, abs=1e-9)
    assert ranked[1]["sizes"]["small"] == pytest.approx(0.2 * 1.6 / 0.2, abs=1e-9)
    assert ranked[0]["residual_mm"] < 1e-9 and ranked[0]["tied"] and ranked[1]["tied"]
    absorbed = next(c for c in ranked if c["parameters"] == ["absorbed"])
    assert not absorbed["tied"] and absorbed["residual_mm"] == pytest.approx(0.16, abs=1e-9)
    assert order.index(["small", "big"]) > order.index(["small"])  # singles first
    assert order.index(["absorbed"]) > order.index(["small", "big"])
    # the same error with the sign reversed ranks the same, with the size reversed
    flipped = {p: PlaneResidual(-e.position_error_mm, -e.deviation_deg) for p, e in errors.items()}
    again = rank_candidates(protocol, flipped, most=10)
    assert [c["parameters"] for c in again] == order
    assert again[0]["sizes"]["big"] == pytest.approx(-0.2, abs=1e-9)


def _mounted(tmp_path: Path, cli, folder: str, urdf: str, link: str) -> Path:
    out = tmp_path / f"{folder}.urdf"
    res = cli("mount", ARMS / folder / urdf, "--link", link, "-o", out)
    assert res.code == 0, res.err
    return out.with_suffix(".yaml")


def test_a_joint_offset_and_its_origin_rotation_are_one_error(tmp_path, cli):
    """The kinematic equivalence agrees with the numerical sensitivity: every grouped origin
    rotation has its joint offset's column (up to sign), on the UR5e (rolled origins) and the
    Gen3 (origins rolled by the URDF's rounded 1.5708)."""
    arms = (
        ("ur5e", "ur5e.urdf", "wrist_3_link"),
        ("kinova_gen3_6dof", "gen3_6dof.urdf", "end_effector_link"),
    )
    for folder, urdf, link in arms:
        setup = resolve_robot(str(_mounted(tmp_path, cli, folder, urdf, link)), {})
        protocol = build_protocol(analyse(setup, AnalysisSettings(samples_per_cycle=24)))
        sens = protocol.sensitivity
        groups = equivalents(setup.model, sens.parameters)
        assert groups, folder
        matrix = sens.array()
        for offset, same in groups.items():
            column = matrix[:, sens.parameters.index(offset)]
            for name in same:
                other = matrix[:, sens.parameters.index(name)]
                assert min(np.abs(column - other).max(), np.abs(column + other).max()) < 1e-3
        first = next(j.name for j in setup.model.chain if j.type != "fixed")
        accuracy = ArmAccuracy(0.05, 0.1)
        assert plausible_size(setup.model, f"{first}.offset", accuracy) == 0.05
        assert plausible_size(setup.model, f"{first}.x", accuracy) == 0.1
        assert plausible_size(setup.model, "needle_tip_needle_joint.roll", accuracy) == 3.0


# -- end to end: the simulated cameras, small frames, few frames ---------------------------

#: (arm folder, URDF, needle link); None: the shipped VS060 (1 mm on its d4). The hidden joint
#: is the one whose 0.2 deg offset the instrument absorbs least (today: the UR5e's
#: shoulder_lift_joint, the Gen3's joint_5, the FR3's fr3_joint3, the VS060's joint_5), the
#: tolerance below what it leaves (at 0.5 mm every 0.2 deg offset on these arms is absorbed:
#: docs/calibration.md, "The diagnosis"), so that a new home pose keeps the case meaningful.
CASES = [
    ("ur5e", "ur5e.urdf", "wrist_3_link"),
    ("kinova_gen3_6dof", "gen3_6dof.urdf", "end_effector_link"),
    ("franka_fr3", "fr3.urdf", "fr3_link8"),
    (None, None, None),
]
SMALL = ["--width", "640", "--height", "480", "--pixel-size-mm", "0.1"]
#: The tolerance is what the hidden offset leaves divided by this.
BREAK = 1.6


def least_absorbed(protocol, setup) -> tuple[str, float]:
    """The movable joint whose 0.2 deg offset the instrument absorbs least: its offset's name
    and the largest position error per plane the instrument's best fit leaves of it (mm)."""
    sens = protocol.sensitivity
    matrix, scale = sens.array(), protocol.tolerance.scale(sens.rows)
    basis = matrix[:, [sens.parameters.index(n) for n in protocol.instrument_parameters]]
    basis = basis / scale[:, None]
    best = ("", 0.0)
    for joint in setup.model.joint_names:
        name = f"{joint}.offset"
        if name not in sens.parameters or not setup.model.parameter(name).is_angular:
            continue
        v = 0.2 * matrix[:, sens.parameters.index(name)] / scale
        left = (v - basis @ np.linalg.lstsq(basis, v, rcond=None)[0]) * scale
        mm = max(abs(x) for x, (_, q) in zip(left, sens.rows) if q == "position_mm")
        best = max(best, (name, float(mm)), key=lambda b: b[1])
    return best


@pytest.mark.slow
@pytest.mark.parametrize("folder,urdf,link", CASES, ids=[c[0] or "vs060" for c in CASES])
def test_a_hidden_joint_offset_is_among_the_first_two(tmp_path, cli, folder, urdf, link):
    if folder:
        spec, needle = _mounted(tmp_path, cli, folder, urdf, link), "needle_tip_needle_joint.x"
        setup = resolve_robot(str(spec), {})
    else:
        spec, needle = "vs060", "d4"
        setup = resolve_robot(spec, default_registry().robots)
    protocol = build_protocol(analyse(setup, AnalysisSettings(samples_per_cycle=24)))
    joint, left_mm = least_absorbed(protocol, setup)
    assert left_mm > 0.05, (joint, left_mm)
    protocol = protocol.with_tolerance(Tolerance(round(left_mm / BREAK, 3), 1.0))
    protocol_file = tmp_path / "protocol.yaml"
    protocol_file.write_text(dump_yaml(protocol))
    target = tmp_path / "cal.urdf"
    res = cli(
        "calibrate",
        spec,
        "--protocol",
        protocol_file,
        "--perturb",
        f"{joint}=0.2,{needle}=1",
        *SMALL,
        "--no-history",
        "-o",
        target,
        "--json",
    )
    assert res.code == 1, res.err
    assert not target.exists()
    doc = json.loads(res.out)
    assert not doc["converged"] and "cannot explain" in doc["stop_reason"]
    first_two = doc["diagnosis"][:2]
    hit = next((c for c in first_two if c["parameters"] == [joint]), None)
    assert hit is not None, (joint, first_two)
    assert hit["sizes"][joint] == pytest.approx(0.2, abs=0.03)
    assert hit["residual_mm"] < 0.05 and hit["residual_deg"] < 0.1 and hit["tied"]
    assert joint in doc["stop_reason"]


def test_perturb_hides_an_arm_parameter_in_the_simulated_robot():
    """``--perturb`` takes any parameter of the model, an arm's joint offset too (degrees),
    and only the simulated physical robot has it: the software model stays nominal."""
    from rcmcal.sim.world import SimulatedSession, parse_perturbation

    setup = resolve_robot("vs060", default_registry().robots)
    deltas = parse_perturbation(setup, "joint_5.offset=0.2,d4=1")
    assert deltas == {"joint_5.offset": pytest.approx(np.radians(0.2)), "joint_6.z": 1e-3}
    session = SimulatedSession(setup, deltas)
    assert session.truth().values["joint_5.offset"] == pytest.approx(np.radians(0.2))
    assert setup.model.values["joint_5.offset"] == 0.0


def test_the_text_names_candidates_with_sizes_equivalents_and_ties(capsys):
    from rcmcal.cli.commands.calibrate_output import _print_diagnosis

    def candidate(name, size, multiple, tied, **extra):
        return {
            "parameters": [name],
            "sizes": {name: size},
            "units": {name: "deg"},
            "class_multiple": multiple,
            "residual_mm": 0.0,
            "residual_deg": 0.0,
            "tied": tied,
            **extra,
        }

    same = {"equivalent": {"a.offset": ["a.pitch"]}}
    _print_diagnosis(
        {
            "diagnosis": [
                candidate("a.offset", 0.2, 4.0, True, **same),
                candidate("b.roll", -0.24, 4.9, True),
            ]
        }
    )
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == (
        "  a.offset (same error: a.pitch) +0.200 deg (4.0 x its class): leaves 0.000 mm, 0.000 deg"
    )
    assert lines[2].startswith("  b.roll -0.240 deg (4.9 x its class)")
    assert lines[2].endswith("(cannot be told apart from the best)")
    assert "cannot tell the tied ones apart" in lines[3]
    _print_diagnosis({"diagnosis": [candidate("a.offset", 0.2, 4.0, True)]})
    assert "tied ones" not in capsys.readouterr().out
