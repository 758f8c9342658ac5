"""The dry run loads what users have: a vendor's description (the KUKA LBR Med 7, meshes
absent, links without inertia, damping 10), and says why a joint cannot follow."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pybullet", reason="the pybullet extra is not installed")
pytest.importorskip("xacro", reason="the xacro extra is not installed")

from rcmcal_plugins.pybullet_driver import PyBulletRobot  # noqa: E402
from rcmcal_plugins.pybullet_urdf import prepare_urdf, pybullet_reason  # noqa: E402

from rcmcal.errors import ManeuverError, RcmcalError  # noqa: E402
from rcmcal.robot.description import DescriptionOptions, read_description  # noqa: E402
from rcmcal.robot.mount import Mount, mount_instrument  # noqa: E402
from rcmcal.robot.resolve import resolve_robot  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "xacro"
MED7 = DATA / "lbr_description" / "urdf" / "med7" / "med7.xacro"


@pytest.fixture(scope="module")
def med7(tmp_path_factory):
    text = read_description(MED7, DescriptionOptions((), (str(DATA),)))
    path = tmp_path_factory.mktemp("med7") / "med7_needle.urdf"
    path.write_text(mount_instrument(text, str(MED7), Mount("lbr_link_ee")))
    setup = resolve_robot(str(path), {})
    spec = setup.plane_specs[0]
    maneuver = setup.controller().maneuver(spec.name, np.asarray(spec.normal, float))
    return setup, maneuver, path


def test_the_vendors_description_loads_and_follows_a_maneuver(med7, caplog):
    setup, maneuver, _ = med7
    robot = PyBulletRobot(setup)
    with caplog.at_level("WARNING"):
        reached = robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    robot.close()
    assert np.abs(reached - maneuver.q).max() < math.radians(0.5)
    notes = " ".join(r.getMessage() for r in caplog.records)
    assert "16 mesh(es) not found and left out" in notes and "--package-path" in notes
    assert "lbr_link_ee" in notes and "0.01 kg" in notes  # the links without <inertial>
    assert robot.rehearsal["assembly_seed"] == 0  # an imperfect assembly unless perfect


def test_meshes_are_found_through_the_package_path(tmp_path):
    package = tmp_path / "src" / "arm_meshes"
    (package / "meshes").mkdir(parents=True)
    (package / "package.xml").write_text("<package><name>arm_meshes</name></package>")
    (package / "meshes" / "a.stl").write_text("solid a\nendsolid a\n")
    urdf = (
        '<robot name="r"><link name="a"><visual><geometry>'
        '<mesh filename="package://arm_meshes/meshes/a.stl"/></geometry></visual></link></robot>'
    )
    found = prepare_urdf(urdf, str(tmp_path / "r.urdf"), [str(tmp_path / "src")])
    assert not found.dropped_meshes and str(package / "meshes" / "a.stl") in found.text
    assert found.default_inertia == ["a"]
    lost = prepare_urdf(urdf, str(tmp_path / "r.urdf"), [])
    assert (
        lost.dropped_meshes == ["package://arm_meshes/meshes/a.stl"] and "<visual" not in lost.text
    )


def test_damping_the_motors_cannot_overcome_is_named(med7, tmp_path):
    setup, maneuver, path = med7
    damped = tmp_path / "damped.urdf"
    damped.write_text(path.read_text().replace('damping="10.0"', 'damping="5000"'))
    robot = PyBulletRobot(setup, urdf=str(damped))
    with pytest.raises(ManeuverError) as caught:
        robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    robot.close()
    message = str(caught.value)
    assert "joint 'lbr_A" in message and 'damping="5000"' in message
    assert "lower the URDF's damping" in message and "\n" not in message


def test_pybullets_own_reason_is_passed_on_in_one_line():
    printed = [
        "pybullet build time: Jan 29 2025 23:17:20",
        "b3Warning[examples/Importers/ImportURDFDemo/UrdfFindMeshFile.h,102]:",
        "/tmp/a.urdf:183: cannot find 'pkg/meshes/link_0.dae' in any directory in urdf path",
        "b3Error[examples/Importers/ImportURDFDemo/BulletUrdfImporter.cpp,121]:",
        "failed to parse link",
    ]
    reason = pybullet_reason(printed)
    assert "cannot find 'pkg/meshes/link_0.dae'" in reason and "failed to parse link" in reason
    assert "build time" not in reason and "b3" not in reason


def test_a_description_pybullet_refuses_says_why_and_keeps_its_banner_off_stderr(tmp_path):
    """A mesh file that exists in a format PyBullet does not read: PyBullet's own words, in
    one line, and nothing of PyBullet's (its build-time banner) on stdout or stderr."""
    broken = tmp_path / "broken.xyz"
    broken.write_bytes(b"\x00" * 10)
    code = f"""
import xml.etree.ElementTree as ET
from rcmcal.robot.resolve import resolve_robot
from rcmcal_plugins.pybullet_driver import PyBulletRobot
setup = resolve_robot("eye5dof.urdf", {{}}, tip_frame="needle_tip")
root = ET.fromstring(setup.model.to_xml())
link = root.find("link[@name='needle_tip']")
shape = ET.SubElement(ET.SubElement(link, "collision"), "geometry")
ET.SubElement(shape, "mesh", filename="{broken}")
ET.ElementTree(root).write("{tmp_path / "r.urdf"}")
robot = PyBulletRobot(setup, urdf="{tmp_path / "r.urdf"}")
try:
    robot._connect()
except Exception as exc:
    print("ERROR", exc)
"""
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=ROOT / "robots" / "urdf",
    )
    assert "build time" not in done.stderr and "build time" not in done.stdout
    assert "Traceback" not in done.stderr, done.stderr
    assert done.stdout.count("\n") == 1 and "ERROR PyBullet cannot load" in done.stdout
    assert "Could not parse collision element for Link:; needle_tip" in done.stdout


def test_a_perfect_rehearsal_is_the_nominal_robot(med7):
    setup, _, _ = med7
    assert PyBulletRobot(setup, perfect=True).physical is setup.model
    drawn = PyBulletRobot(setup, seed=4).physical
    name = setup.instrument_parameters[0]
    assert drawn.values[name] != setup.model.values[name]
    with pytest.raises(RcmcalError):
        PyBulletRobot(setup, urdf=str(ROOT / "missing.urdf"))
