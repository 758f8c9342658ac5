"""Impossible inertias in a vendor's URDF are named, link by link (issue 35)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from rcmcal.robot.inertia import impossible_inertias


def _link(name: str, mass: float, **inertia: float) -> str:
    terms = {k: 0.0 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")} | inertia
    values = " ".join(f'{k}="{v:g}"' for k, v in terms.items())
    return (
        f'<link name="{name}"><inertial><mass value="{mass:g}"/>'
        f"<inertia {values}/></inertial></link>"
    )


URDF = (
    '<robot name="r">'
    + _link("good", 1.0, ixx=0.01, iyy=0.02, izz=0.025)
    + _link("flat", 1.0, ixx=0.01, iyy=0, izz=0)  # iyy = izz = 0
    + _link("skewed", 1.0, ixx=0.01, iyy=0.01, izz=0.01, ixy=1)  # ixy = 1, small diagonal
    + _link("rod", 1.0, ixx=0.001, iyy=0.001, izz=0.05)  # 0.05 > 0.001 + 0.001
    + _link("frame", 0.0)  # massless, all zero: a frame, not a body
    + '<link name="bare"/>'
    + "</robot>"
)


def test_each_impossible_inertia_is_one_line_naming_its_link():
    lines = impossible_inertias(ET.fromstring(URDF))
    assert len(lines) == 3
    flat, skewed, rod = lines
    assert flat.startswith("link 'flat': inertia not positive definite") and "iyy 0" in flat
    assert skewed.startswith("link 'skewed': inertia not positive definite") and "ixy 1" in skewed
    assert rod.startswith("link 'rod': principal moments") and "triangle inequality" in rod


def test_the_dry_run_warns_about_a_vendors_impossible_inertias(eye5dof, tmp_path, caplog):
    pytest.importorskip("pybullet", reason="the pybullet extra is not installed")
    from rcmcal_plugins.pybullet_driver import PyBulletRobot

    root = ET.fromstring(eye5dof.model.to_xml())
    links = root.findall("link")
    bad = {links[1].get("name"): {"ixx": 0.01}, links[2].get("name"): {"ixx": 0.01, "ixy": 1}}
    for link in links:
        terms = bad.get(link.get("name"), {"ixx": 0.01, "iyy": 0.01, "izz": 0.01})
        link.insert(0, ET.fromstring(_link("x", 0.5, **terms)).find("inertial"))
    path = tmp_path / "vendor.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    robot = PyBulletRobot(eye5dof, urdf=str(path))
    with caplog.at_level("WARNING"):
        robot._connect()
    robot.close()
    warned = [r.getMessage() for r in caplog.records if "inertia of link" in r.getMessage()]
    assert len(warned) == 2, warned
    for name, line in zip(bad, warned):
        assert f"link {name!r}: inertia not positive definite" in line and "<inertial>" in line
