"""``rcmcal mount`` and the needle check: an instrument added to a vendor's flange, and a
warning when a tip has none."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from rcmcal.errors import RobotModelError
from rcmcal.robot.description import DescriptionOptions, read_description
from rcmcal.robot.model import RobotModel
from rcmcal.robot.mount import Mount, mount_instrument, tip_has_needle
from rcmcal.robot.resolve import resolve_robot
from rcmcal.robot.spec import load_robot_spec

DATA = Path(__file__).resolve().parents[1] / "data" / "xacro"
MED7 = DATA / "lbr_description" / "urdf" / "med7" / "med7.xacro"
PACKAGES = DescriptionOptions((), (str(DATA),))


@pytest.fixture(scope="module")
def med7_text() -> bytes:
    pytest.importorskip("xacro", reason="the xacro extra is not installed")
    return read_description(MED7, PACKAGES)


def test_the_mounted_tip_sits_where_the_holder_and_needle_put_it(med7_text):
    mount = Mount("lbr_link_ee", (0.01, 0.0, 0.005), (0.0, math.pi / 2, 0.0), 0.04, 0.001)
    model = RobotModel.from_xml(mount_instrument(med7_text, "med7", mount), "m", "needle_tip")
    flange = model.frame_pose(np.zeros(model.dof), model.frame_id("lbr_link_ee"))
    tip = model.frame_pose(np.zeros(model.dof), model.frame_id("needle_tip"))
    local = flange.actInv(tip)
    # the holder turned 90 deg about y: its +z (the needle) along the flange's +x
    assert np.allclose(local.translation, [0.01 + 0.04, 0.0, 0.005], atol=1e-9)
    assert np.allclose(local.rotation[:, 2], [1.0, 0.0, 0.0], atol=1e-9)
    assert tip_has_needle(model, "needle_tip")


def test_the_bare_flange_warns_and_points_to_mount(med7_text, tmp_path):
    bare = tmp_path / "med7.urdf"
    bare.write_bytes(med7_text)
    with pytest.warns(UserWarning, match=r"'lbr_link_ee' .* no needle-like link.*rcmcal mount"):
        resolve_robot(str(bare), {})
    mounted = tmp_path / "mounted.urdf"
    mounted.write_text(mount_instrument(med7_text, "med7", Mount("lbr_link_ee")))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        setup = resolve_robot(str(mounted), {})  # the needle is the tool frame now
    assert setup.spec.tip_frame == "needle_tip"
    assert setup.spec.instrument_parameters == tuple(f"needle_tip_needle_joint.{a}" for a in "xyz")


@pytest.mark.parametrize(
    "mount, message",
    [
        (Mount("flange"), "no link 'flange'"),
        (Mount("lbr_link_ee", tip_frame="lbr_link_7"), "a link 'lbr_link_7' exists"),
        (Mount("lbr_link_ee", needle_length_m=0.0), "must be positive"),
        (Mount("lbr_link_ee", offset_m=(math.nan, 0, 0)), "must be finite"),
    ],
)
def test_a_mount_that_cannot_be_is_one_line(med7_text, mount, message):
    with pytest.raises(RobotModelError, match=message):
        mount_instrument(med7_text, "med7", mount)


def test_mount_takes_xacro_and_writes_a_robot_spec(cli, tmp_path):
    pytest.importorskip("xacro", reason="the xacro extra is not installed")
    out = tmp_path / "med7_needle.urdf"
    argv = ["mount", MED7, "--package-path", DATA, "--link", "lbr_link_ee", "-o", out]
    result = cli(*argv, "--needle-length-mm", "40", "--offset-mm", "0,0,10")
    assert result.code == 0, result.err
    spec = load_robot_spec(tmp_path / "med7_needle.yaml")
    assert (spec.tip_frame, spec.needle_length_m) == ("needle_tip", pytest.approx(0.04))
    assert len(spec.home) == 7 and any(abs(v) > 0.1 for v in spec.home.values())
    assert "instrument mounted by `rcmcal mount`" in out.read_text()
    other = tmp_path / "other.urdf"
    bad = cli("mount", MED7, "--package-path", DATA, "--link", "flange", "-o", other)
    assert bad.code == 2 and len(bad.err_lines) == 1 and "no link 'flange'" in bad.err
    assert not other.exists()


def test_a_yaml_spec_without_home_gets_the_bare_urdfs_derived_home(med7_text, tmp_path):
    mounted = tmp_path / "mounted.urdf"
    mounted.write_text(mount_instrument(med7_text, "med7", Mount("lbr_link_ee")))
    spec = tmp_path / "arm.yaml"
    spec.write_text("name: arm\nurdf: mounted.urdf\ntip_frame: needle_tip\n")
    from_spec = resolve_robot(str(spec), {})
    bare = resolve_robot(str(mounted), {})
    assert np.allclose(from_spec.home, bare.home) and np.abs(from_spec.home).max() > 0.1


def test_a_written_urdf_keeps_the_files_header_comments(med7_text):
    text = med7_text.decode().replace("<robot", "<!-- the vendor's header -->\n<robot", 1)
    mounted = mount_instrument(text, "med7", Mount("lbr_link_ee"))
    assert "<!-- the vendor's header -->" in mounted.split("<robot")[0]
    model = RobotModel.from_xml(mounted, "mounted", "needle_tip")
    written = model.with_deltas({"needle_tip_needle_joint.z": 0.001}).to_xml()
    assert "<!-- the vendor's header -->" in written.split("<robot")[0]
    assert RobotModel.from_xml(written).values["needle_tip_needle_joint.z"] == pytest.approx(0.036)


@pytest.mark.slow
def test_new_plugin_mounts_straight_from_the_vendors_xacro(cli, tmp_path):
    pytest.importorskip("xacro", reason="the xacro extra is not installed")
    common = ["--urdf", MED7, "--package-path", DATA]
    bare = cli("new-plugin", "med7-bare", *common, "-o", tmp_path / "bare")
    assert bare.code == 0, bare.err
    assert "no needle-like link" in bare.err and f"rcmcal mount {MED7}" in bare.err
    mounted = cli("new-plugin", "med7-needle", *common, "--mount", "lbr_link_ee",
                  "--needle-length-mm", "40", "-o", tmp_path / "mounted")  # fmt: skip
    assert mounted.code == 0, mounted.err
    assert "needle-like" not in mounted.err
    module = (tmp_path / "mounted" / "src" / "rcmcal_med7_needle" / "__init__.py").read_text()
    assert 'TIP_FRAME = "needle_tip"' in module and "NEEDLE_LENGTH_MM = 40" in module
    packaged = tmp_path / "mounted" / "src" / "rcmcal_med7_needle" / "urdf" / "med7_mounted.urdf"
    assert "needle_tip_needle_joint" in packaged.read_text()


@pytest.mark.parametrize(
    "flags", [["--rcm-distance-mm", "1000"], ["--tip-frame", "link_5"], ["--link", "nowhere"]]
)
def test_a_mount_that_fails_writes_nothing(cli, tmp_path, flags):
    """All or nothing (issue 36): the description is resolved from a staged copy first."""
    vs060 = Path(__file__).parents[2] / "robots" / "urdf" / "vs060.urdf"
    link = [] if "--link" in flags else ["--link", "link_6"]
    tip = [] if "--tip-frame" in flags else ["--tip-frame", "tip2"]
    result = cli("mount", vs060, *link, *tip, *flags, "-o", tmp_path / "out.urdf")
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert list(tmp_path.iterdir()) == []


def test_mount_simulate_and_evaluate_share_one_23g_needle(cli):
    """One needle default (0.642 mm, 23G): mount's, the simulator's and evaluate's, and the
    help calls the length shoulder to tip, as the report does."""
    import inspect

    from rcmcal.robot.mount import DEFAULT_NEEDLE_DIAMETER_MM
    from rcmcal.sim.looks import Look
    from rcmcal.vision.evaluate import evaluate_observations
    from rcmcal.vision.needle_depth import NEEDLE_DIAMETER_MM

    assert NEEDLE_DIAMETER_MM == pytest.approx(0.642)
    assert DEFAULT_NEEDLE_DIAMETER_MM == NEEDLE_DIAMETER_MM
    assert Mount("link").needle_diameter_m == pytest.approx(NEEDLE_DIAMETER_MM * 1e-3)
    assert 2 * Look().needle_radius_m == pytest.approx(NEEDLE_DIAMETER_MM * 1e-3)
    defaults = inspect.signature(evaluate_observations).parameters
    assert defaults["needle_diameter_mm"].default == NEEDLE_DIAMETER_MM
    result = cli("mount", "--help")
    assert "shoulder" in result.out and "holder to tip" not in result.out
    assert "0.642" in result.out
