"""One build path for every kind: a factory that raises, or returns the wrong object, is one
line naming the kind, the name and the plugin, exit code 2, through the CLI."""

from __future__ import annotations

import pytest

from rcmcal.contracts import OPTIONAL, complete
from rcmcal.errors import PluginError
from rcmcal.plugin.build import build
from rcmcal.plugin.manager import default_registry
from rcmcal.plugin.specs import SegmenterSpec, TrackerDriverSpec
from tests.plugin_fixtures import activate, make_distribution

#: A plugin of one entry per kind whose factory is ``FACTORY`` (raising or returning junk).
SOURCE = """
from rcmcal.plugin import (CameraDriverSpec, RobotDriverSpec, RobotSpec, SegmenterSpec,
                           TrackerDriverSpec, hookimpl)

def broken(**_):
    FACTORY

@hookimpl
def rcmcal_robot_drivers():
    return [RobotDriverSpec("bad-robot-driver", "d", factory=broken)]

@hookimpl
def rcmcal_camera_drivers():
    return [CameraDriverSpec("bad-camera", "d", factory=broken)]

@hookimpl
def rcmcal_tracker_drivers():
    return [TrackerDriverSpec("bad-tracker", "d", factory=broken)]

@hookimpl
def rcmcal_segmenters():
    return [SegmenterSpec("bad-segmenter", "d", factory=broken)]
"""
RAISES = "raise ZeroDivisionError('the plugin author divided by zero\\nsecond line')"
JUNK = "return 42"

#: Per kind: the flags of `rcmcal calibrate eye5dof` that build it.
FLAGS = {
    "robot driver": ["--robot-driver", "bad-robot-driver"],
    "camera driver": ["--camera-driver", "bad-camera"],
    "tracker driver": ["--tracker-driver", "bad-tracker"],
    "segmenter": ["--segmenter", "bad-segmenter"],
}


@pytest.fixture()
def broken_plugin(tmp_path, monkeypatch):
    """Install the plugin of :data:`SOURCE` with its factory's body, for in-process CLI calls."""
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)

    def install(body: str) -> None:
        root = tmp_path / "dist"
        source = SOURCE.replace("FACTORY", body)
        activate(monkeypatch, make_distribution(root, "fake-factories", "fake_factories", source))
        default_registry.cache_clear()

    yield install
    default_registry.cache_clear()


@pytest.mark.parametrize("kind", sorted(FLAGS))
@pytest.mark.parametrize("body, said", [(RAISES, "raised ZeroDivisionError"), (JUNK, "int")])
def test_a_bad_factory_is_one_line_exit_2_for_every_kind(
    broken_plugin, cli, tmp_path, kind, body, said
):
    broken_plugin(body)
    out = tmp_path / "out.urdf"
    done = cli("calibrate", "eye5dof", *FLAGS[kind], "-o", out)
    assert done.code == 2, done.err
    assert len(done.err_lines) == 1 and "Traceback" not in done.err, done.err
    line = done.err_lines[0]
    name = FLAGS[kind][1]
    assert f"{kind} {name!r} (plugin 'fake_factories')" in line and said in line, line
    if body == RAISES:
        assert "second line" not in line  # the first line of the plugin's message only
    else:
        assert "not a " + kind in line
    assert not out.exists()


ROBOT_SOURCE = """
from rcmcal.plugin import RobotSpec, hookimpl

@hookimpl
def rcmcal_robots():
    BODY
"""


@pytest.mark.parametrize(
    "body, said",
    [("raise RuntimeError('no URDF here')", "no URDF here"), ("return [42]", "got int")],
)
def test_a_bad_robot_hook_is_one_error_line_naming_the_plugin(
    tmp_path, monkeypatch, cli, body, said
):
    """A robot is a descriptor: its hook is its factory. The plugin is skipped (a warning) and
    naming its robot is one error line that names the plugin and why it failed."""
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)
    source = ROBOT_SOURCE.replace("BODY", body)
    activate(monkeypatch, make_distribution(tmp_path, "fake-arm", "fake_arm", source))
    default_registry.cache_clear()
    try:
        done = cli("calibrate", "fake-arm", "-o", tmp_path / "out.urdf")
    finally:
        default_registry.cache_clear()
    assert done.code == 2 and "Traceback" not in done.err
    errors = [line for line in done.err_lines if line.startswith("rcmcal: error")]
    assert len(errors) == 1, done.err
    assert "unknown robot 'fake-arm'" in errors[0] and "'fake_arm'" in errors[0]
    assert said in errors[0]


def test_build_checks_completes_and_names_the_plugin():
    class Tracker:
        def open(self): ...
        def close(self): ...
        def start(self): ...
        def stop(self): ...
        def poses(self): ...

    spec = TrackerDriverSpec("t", "d", factory=Tracker)
    tracker = build(spec, {}, "my_plugin")
    assert tracker.tool is None  # the optional member, given its declared default
    lacking = TrackerDriverSpec("t", "d", factory=lambda: object())
    with pytest.raises(
        PluginError, match=r"tracker driver 't' \(plugin 'my_plugin'\).*no open\(\)"
    ):
        build(lacking, {}, "my_plugin")


def test_complete_gives_every_optional_member_its_default_once():
    class Camera:
        def stop(self):
            self.stopped = True

    camera = complete(Camera(), "camera driver")
    assert {m.name for m in OPTIONAL["camera driver"]} <= set(vars(camera))
    assert camera.pixel_size_mm is None and camera.frame_size is None
    camera.abort()  # default: the camera's own stop()
    assert camera.stopped

    class Segmenter:
        thread_safe = True

        def segment(self, image): ...

    segmenter = complete(Segmenter(), "segmenter")
    assert segmenter.thread_safe is True  # declared: kept
    assert segmenter.image_need == "stored" and segmenter.segment_window is None

    class Slotted:
        __slots__ = ()

        def segment(self, image): ...

    with pytest.raises(PluginError, match="subclass rcmcal.plugin.SegmenterBase"):
        build(SegmenterSpec("s", "d", factory=Slotted), {})


@pytest.mark.parametrize("body, said", [(RAISES, "raised ZeroDivisionError"), (JUNK, "int")])
def test_record_builds_its_camera_through_the_same_path(broken_plugin, cli, tmp_path, body, said):
    broken_plugin(body)
    out = tmp_path / "frames"
    done = cli("record", "--camera-driver", "bad-camera", "--frames", "1", "-o", out)
    assert done.code == 2 and len(done.err_lines) == 1, done.err
    assert "camera driver 'bad-camera' (plugin 'fake_factories')" in done.err and said in done.err
    assert not out.exists()
