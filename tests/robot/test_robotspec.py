"""YAML robot specs: loading, validation messages, round trip, and use as ROBOT on the CLI."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest
import yaml

from rcmcal.errors import RcmcalError
from rcmcal.geometry.plane import PlaneSpec
from rcmcal.robot.spec import RobotSpecError, dump_robot_spec, load_robot_spec

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE_URDF = ROOT / "examples/rcmcal-example-arm/src/rcmcal_example_arm/urdf/example_arm.urdf"

VALID = {
    "name": "myarm",
    "description": "the example arm, declared in YAML",
    "urdf": "urdf/example_arm.urdf",
    "tip_frame": "needle_tip",
    "needle_axis": "z",
    "home": {"shoulder": 30, "elbow": 90, "wrist_pitch": 60},
    "aliases": {"t1": "holder.z", "t2": "holder.y"},
    "instrument_parameters": ["t1", "t2", "holder.x"],
    "planes": [{"name": "xz", "normal": [0, 1, 0]}, {"name": "yz", "normal": [1, 0, 0]}],
    "needle_length_mm": 35,
    "rcm_distance_mm": 20,
}


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "urdf").mkdir()
    shutil.copyfile(EXAMPLE_URDF, tmp_path / "urdf" / "example_arm.urdf")
    return tmp_path


def write(folder: Path, document, name: str = "robot.yaml") -> Path:  # noqa: ANN001
    path = folder / name
    text = document if isinstance(document, str) else yaml.safe_dump(document, sort_keys=False)
    path.write_text(text)
    return path


def changed(**changes):  # noqa: ANN003
    document = dict(VALID)
    for key, value in changes.items():
        if value is None:
            document.pop(key)
        else:
            document[key] = value
    return document


def test_a_valid_spec_loads_in_si_units(folder):
    spec = load_robot_spec(write(folder, VALID))
    assert spec.name == "myarm"
    assert Path(spec.urdf) == (folder / "urdf" / "example_arm.urdf").resolve()
    assert spec.home["elbow"] == pytest.approx(math.radians(90))
    assert spec.needle_length_m == pytest.approx(0.035)
    assert spec.rcm_distance_m == pytest.approx(0.020)
    assert spec.needle_axis == (0.0, 0.0, 1.0)
    assert spec.planes == (PlaneSpec("xz", (0.0, 1.0, 0.0)), PlaneSpec("yz", (1.0, 0.0, 0.0)))
    assert spec.instrument_parameters == ("t1", "t2", "holder.x")


def test_only_name_urdf_and_tip_frame_are_required(folder):
    minimal = {k: VALID[k] for k in ("name", "urdf", "tip_frame")}
    spec = load_robot_spec(write(folder, minimal))
    assert spec.home == {} and spec.planes == () and spec.needle_length_m == pytest.approx(0.035)


def test_needle_axis_as_a_vector_is_normalised(folder):
    spec = load_robot_spec(write(folder, changed(needle_axis=[0, 0, -2])))
    assert spec.needle_axis == (0.0, 0.0, -1.0)


def test_prismatic_home_values_are_millimetres(folder):
    spec = load_robot_spec(
        write(
            folder,
            {
                **VALID,
                "urdf": str(ROOT / "robots/urdf/eye5dof.urdf"),
                "home": {"x": 5, "theta2": 10},
                "aliases": {},
                "instrument_parameters": [],
                "planes": [],
            },
        )
    )
    assert spec.home == {"x": pytest.approx(0.005), "theta2": pytest.approx(math.radians(10))}


@pytest.mark.parametrize(
    ("document", "message"),
    [
        (changed(tip_fame="x"), r"unknown key 'tip_fame' \(did you mean 'tip_frame'\?\)"),
        (changed(name=None), "missing required key 'name'"),
        (changed(name=3), "'name' must be a non-empty string, got int 3"),
        (changed(urdf="nowhere.urdf"), "'urdf': file 'nowhere.urdf' not found"),
        (
            changed(tip_frame="needle_tp"),
            r"tip frame 'needle_tp' does not exist.*did you mean 'needle_tip'",
        ),
        (changed(needle_axis="w"), "'needle_axis': 'w': give x, y, z"),
        (changed(needle_axis=[0, 0, 0]), "'needle_axis': must not be the zero vector"),
        (changed(home={"elbw": 3}), r"'home'.*unknown joint 'elbw' \(did you mean 'elbow'\?\)"),
        (changed(home={"elbow": "ninety"}), "'home.elbow' must be a number, got str"),
        (changed(home={"elbow": 170}), "'home'.*degrees.*joint 'elbow' at 170.00 deg is outside"),
        (changed(home=[1, 2]), "'home' must be a mapping"),
        (
            changed(aliases={"t1": "holder.w"}),
            r"'aliases.t1': alias 't1' -> 'holder.w': not a parameter",
        ),
        (changed(aliases={"holder.z": "holder.z"}), "alias 'holder.z' is already a parameter"),
        (
            changed(instrument_parameters=["t9"]),
            "unknown parameter 't9', neither an alias nor a parameter",
        ),
        (changed(instrument_parameters="t1"), "'instrument_parameters' must be a list"),
        (changed(planes=[{"name": "xz", "normal": [0, 1, 0]}]), "exactly two"),
        (
            changed(
                planes=[{"name": "a", "normal": [0, 1, 0]}, {"name": "a", "normal": [1, 0, 0]}]
            ),
            "both planes are named 'a'",
        ),
        (changed(needle_length_mm="35 mm"), "'needle_length_mm' must be a number"),
        (
            changed(rcm_distance_mm=40),
            r"'rcm_distance_mm': the RCM distance from the tip \(40 mm\) must lie between 0 and",
        ),
        (changed(format_version=2), "format_version 2 is not supported"),
        ("name: [unclosed\n", "not valid YAML at line"),
        ("- just\n- a list\n", "expected a mapping"),
    ],
)
def test_precise_messages(folder, document, message):
    path = write(folder, document)
    with pytest.raises(RobotSpecError, match=message) as info:
        load_robot_spec(path)
    assert str(path) in str(info.value)  # every message names the file
    assert isinstance(info.value, RcmcalError)  # the CLI shows it as one line, exit 2


def test_a_missing_spec_file(tmp_path):
    with pytest.raises(RobotSpecError, match="robot spec not found"):
        load_robot_spec(tmp_path / "none.yaml")


def test_a_broken_urdf_is_reported_under_the_urdf_key(folder):
    (folder / "urdf" / "example_arm.urdf").write_text("<robot name='x'><link></robot>")
    with pytest.raises(RobotSpecError, match="'urdf': malformed URDF"):
        load_robot_spec(write(folder, VALID))


def test_dump_and_load_round_trip(folder):
    spec = load_robot_spec(write(folder, VALID))
    out = folder / "elsewhere" / "copy.yaml"
    text = dump_robot_spec(spec, out, header="written by a test")
    assert text.startswith("# written by a test\n# home: degrees")
    assert yaml.safe_load(text)["urdf"] == "../urdf/example_arm.urdf"
    again = load_robot_spec(out)
    assert again.home == pytest.approx(spec.home)
    assert (again.name, again.urdf, again.aliases, again.planes) == (
        spec.name,
        spec.urdf,
        spec.aliases,
        spec.planes,
    )


def test_a_yaml_spec_is_a_robot_on_the_command_line(folder, cli, monkeypatch):
    write(folder, VALID)
    monkeypatch.chdir(folder)
    done = cli("trajectory", "robot.yaml", "--plane", "yz", "-o", "traj.csv")
    assert done.code == 0, done.err
    header = (folder / "traj.csv").read_text().splitlines()[0]
    assert header.startswith("time_s,angle_deg,waist_rad,shoulder_rad")


def test_a_bad_yaml_spec_on_the_command_line_is_one_line_and_exit_2(folder, cli, monkeypatch):
    write(folder, changed(home={"elbw": 3}))
    monkeypatch.chdir(folder)
    done = cli("trajectory", "robot.yaml", "--plane", "yz")
    assert done.code == 2
    assert "Traceback" not in done.err and len(done.err_lines) == 1
    assert "unknown joint 'elbw'" in done.err
