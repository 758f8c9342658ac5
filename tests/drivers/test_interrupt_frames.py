"""Ctrl-C or SIGTERM mid-maneuver: the robot driver's stop() is called, the frames grabbed so
far are kept in a folder ``rcmcal evaluate`` reads, and no output is written half-way."""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.drivers.frames import BackgroundCapture, Frame
from rcmcal.drivers.rig_session import PlaneCamera, RigMeasurement
from tests.plugin_fixtures import make_distribution
from tests.signals import default_signals

SEGMENTER = OpenCVSegmenter()

#: Frames the stalling camera delivers before it goes quiet (of 121 in a maneuver).
DELIVERED = 30
PIXEL_SIZE_MM = 0.1

PLUGIN = f'''
"""A sim robot whose stop() says so, and a camera that stalls mid-maneuver."""
import sys
import time

from rcmcal.plugin import BackgroundCapture, CameraDriverSpec, DriverOption, RobotDriverSpec, hookimpl
from rcmcal.sim.drivers import SimCamera, SimRobotDriver


class StoppableRobot(SimRobotDriver):
    def stop(self):
        print("TEST: robot stop() called", file=sys.stderr, flush=True)


class StallingCamera(BackgroundCapture):
    """Renders the maneuver as the sim camera does, delivers its first frames one by one, then
    goes quiet (a trigger line that stopped); stop() waits for the rest, which never come."""

    def __init__(self, setup, plane, robot, deliver={DELIVERED}):
        self.sim = SimCamera(setup, plane, robot, width=640, height=480, pixel_size_mm={PIXEL_SIZE_MM})
        self.pixel_size_mm = {PIXEL_SIZE_MM}
        self.robot, self.deliver = robot, deliver

    def open(self):
        self.sim.open()

    def close(self):
        pass

    def start(self):
        self.sim.start()
        self.rendered, self.next = None, 0
        super().start()

    def grab(self, count, timeout_s=None):
        while self.robot.reached is None:  # the motion has not begun
            if self._stopping.wait(0.01):
                return []
        if self.rendered is None:
            self.sim.stop()
            self.rendered = self.sim.frames()
        if self.next < self.deliver:
            self.next += 1
            return [next(self.rendered)]
        print("TEST: stalled", file=sys.stderr, flush=True)
        self._stopping.wait()
        return []

    def stop(self):
        while True:  # waits for the maneuver's frames, as a triggered camera does
            time.sleep(0.02)


@hookimpl
def rcmcal_robot_drivers():
    option = DriverOption("seed", "int", 0, minimum=0)
    return [RobotDriverSpec("stoppable", "test", StoppableRobot, (option,), context=("joint_limits",))]


@hookimpl
def rcmcal_camera_drivers():
    option = DriverOption("deliver", "int", {DELIVERED}, minimum=1)
    return [CameraDriverSpec("stalling", "test", StallingCamera, (option,), context=("setup", "plane", "robot"))]
'''


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory):
    root = tmp_path_factory.mktemp("plugin")
    make_distribution(root, "fake-stalling", "fake_stalling", PLUGIN)
    return root


def _start(plugin_path: Path, *argv: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(plugin_path), *sys.path])}
    command = [sys.executable, "-m", "rcmcal", "calibrate", "eye5dof"]
    command += ["--robot-driver", "stoppable", "--camera-driver", "stalling", *argv]
    return subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=default_signals,  # a known disposition, even from a background job
    )


def _interrupt_when_stalled(process: subprocess.Popen, signum: int) -> str:
    seen = []
    for line in process.stderr:
        seen.append(line)
        if line.startswith("TEST: stalled"):
            break
    else:
        process.wait(timeout=60)
        raise AssertionError("the camera never stalled:\n" + "".join(seen))
    process.send_signal(signum)
    _, rest = process.communicate(timeout=120)
    return "".join(seen) + rest


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupt_keeps_the_frames_grabbed_and_writes_nothing_else(
    plugin_path, tmp_path, signum, cli
):
    out = tmp_path / "calibrated.urdf"
    process = _start(plugin_path, "-o", str(out), "--report", str(tmp_path / "report.html"))
    err = _interrupt_when_stalled(process, signum)
    assert process.returncode == 130, err
    lines = err.strip().splitlines()
    assert lines[-1] == "rcmcal: interrupted"
    assert "TEST: robot stop() called" in err
    kept = Path(f"{out}.interrupted-frames")
    assert lines[-2] == (
        f"rcmcal: kept the {DELIVERED} frames of plane xz (maneuver 1, 121 samples commanded) in "
        f"{kept}; measure them with `rcmcal evaluate {kept} --pixel-size-mm {PIXEL_SIZE_MM:g} "
        "--needle-length-mm 35`"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == [kept.name]  # no URDF, report, .part
    names = sorted(p.name for p in kept.iterdir())
    assert names == sorted(["frames.json", *(f"frame_{i:04d}.png" for i in range(DELIVERED))])
    document = json.loads((kept / "frames.json").read_text())
    assert document["interrupted"] is True and document["complete"] is False
    assert (document["plane"], document["maneuver"], document["commanded_samples"]) == (
        "xz",
        1,
        121,
    )
    assert [row["index"] for row in document["frames"]] == list(range(DELIVERED))

    # the kept frames measure like the same frames measured in the loop would
    result = cli(
        "evaluate", kept, "--pixel-size-mm", PIXEL_SIZE_MM, "--needle-length-mm", 35, "--json"
    )
    assert result.code == 0, result.err
    evaluation = json.loads(result.out)
    assert evaluation["frames"] == DELIVERED
    reference = _measure_first_frames_in_process(DELIVERED)
    assert evaluation["rcm_to_tip_mm"] == pytest.approx(reference["rcm_to_tip_mm"], abs=1e-6)
    assert evaluation["deviation_deg"] == pytest.approx(reference["deviation_deg"], abs=1e-6)


def _measure_first_frames_in_process(count: int) -> dict:
    """The first ``count`` frames of the same maneuver, rendered and measured in memory."""
    from rcmcal.plugin.manager import default_registry
    from rcmcal.robot.resolve import resolve_robot
    from rcmcal.sim.drivers import SimCamera, SimRobotDriver
    from rcmcal.vision.evaluate import evaluate_frames

    setup = resolve_robot("eye5dof", default_registry().robots)
    robot = SimRobotDriver(setup, seed=0)
    camera = SimCamera(setup, "xz", robot, width=640, height=480, pixel_size_mm=PIXEL_SIZE_MM)
    spec = setup.plane_spec("xz")
    from rcmcal.analysis.analyzer import analyse
    from rcmcal.analysis.protocol import build_protocol

    s = build_protocol(analyse(setup)).maneuver
    maneuver = setup.controller().maneuver(
        "xz",
        np.asarray(spec.normal, float),
        amplitude_rad=np.radians(s.amplitude_deg),
        repetitions=s.repetitions,
        samples_per_cycle=s.samples_per_cycle,
    )
    camera.start()
    robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    camera.stop()
    frames = list(itertools.islice(camera.frames(), count))
    return evaluate_frames(
        [f.image for f in frames],
        pixel_size_mm=PIXEL_SIZE_MM,
        needle_length_mm=35.0,
        segmenter=SEGMENTER,
    )


@pytest.mark.slow
def test_without_an_output_the_frames_are_not_kept_and_it_says_so(plugin_path, tmp_path):
    process = _start(plugin_path)
    err = _interrupt_when_stalled(process, signal.SIGINT)
    assert process.returncode == 130, err
    lines = err.strip().splitlines()
    assert lines[-2] == (
        f"rcmcal: the {DELIVERED} frames of plane xz (maneuver 1, 121 samples commanded) were "
        "not kept (give -o or --keep-frames DIR to keep them)"
    )
    assert lines[-1] == "rcmcal: interrupted"


@pytest.mark.slow
def test_keep_frames_names_the_folder(plugin_path, tmp_path):
    folder = tmp_path / "kept"
    folder.mkdir()  # an empty folder is fine
    process = _start(plugin_path, "--keep-frames", str(folder))
    err = _interrupt_when_stalled(process, signal.SIGTERM)
    assert process.returncode == 130, err
    assert f"in {folder};" in err
    assert len(list(folder.glob("frame_*.png"))) == DELIVERED


def test_a_nonempty_keep_frames_folder_is_refused_before_anything_moves(cli, tmp_path):
    folder = tmp_path / "kept"
    folder.mkdir()
    (folder / "old.png").write_bytes(b"")
    result = cli("calibrate", "eye5dof", "--keep-frames", folder)
    assert result.code == 2 and len(result.err_lines) == 1
    assert "is not empty" in result.err


def test_an_earlier_interrupted_folder_is_never_overwritten(tmp_path):
    from rcmcal.cli.commands.calibrate_output import _keep_folder

    out = str(tmp_path / "cal.urdf")
    assert _keep_folder(None, out) == tmp_path / "cal.urdf.interrupted-frames"
    (tmp_path / "cal.urdf.interrupted-frames").mkdir()
    assert _keep_folder(None, out) == tmp_path / "cal.urdf.interrupted-frames"  # empty: reused
    (tmp_path / "cal.urdf.interrupted-frames" / "frame_0000.png").write_bytes(b"x")
    assert _keep_folder(None, out) == tmp_path / "cal.urdf.interrupted-frames-2"
    assert _keep_folder(None, None) is None


# -- the rig measurement, in process ----------------------------------------------------------


class _Robot:
    def __init__(self, interrupt=False):
        self.interrupt, self.stops = interrupt, 0

    def execute(self, joint_names, times_s, q):
        if self.interrupt:
            raise KeyboardInterrupt
        return q

    def stop(self):
        self.stops += 1


class _Camera(BackgroundCapture):
    """Grabs blank frames until stopped (five, or none when ``deliver`` is False); its stop()
    and abort() can fail."""

    def __init__(self, fail=False, deliver=True):
        self.fail, self.deliver, self.grabbed = fail, deliver, 0

    def open(self):
        pass

    def close(self):
        pass

    def grab(self, count, timeout_s=None):
        if not self.deliver or self.grabbed >= 5:
            self._stopping.wait()
            return []
        self.grabbed += 1
        return [Frame(np.zeros((8, 8), np.uint8), 0, 0.0)]

    def stop(self):
        if self.fail:
            raise RuntimeError("the camera broke while stopping")
        super().stop()

    def abort(self):
        if self.fail:
            raise RuntimeError("the camera broke while stopping")
        super().abort()


@pytest.fixture(scope="module")
def maneuver(eye5dof):
    spec = eye5dof.plane_specs[0]
    return eye5dof.controller().maneuver(spec.name, np.asarray(spec.normal, float))


def test_an_interrupt_while_moving_stops_the_robot_and_holds_the_frames(maneuver):
    robot, camera = _Robot(interrupt=True), _Camera()
    rig = RigMeasurement(robot, {"xz": PlaneCamera(camera, pixel_size_mm=0.1)}, 35.0, SEGMENTER)
    import time

    original = robot.execute

    def slow_execute(*args):
        time.sleep(0.3)  # the camera grabs meanwhile
        return original(*args)

    robot.execute = slow_execute
    with pytest.raises(KeyboardInterrupt):
        rig.measure("xz", maneuver)
    assert robot.stops == 1
    held = rig.interrupted
    assert (held.plane, held.number, held.complete) == ("xz", 1, False)
    assert len(held.frames) == 5 and held.maneuver is maneuver


def test_an_interrupt_while_measuring_holds_the_complete_maneuver(maneuver, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    # the frames are observed as they arrive; the RCM is measured once they are all in
    monkeypatch.setattr("rcmcal.vision.evaluate.evaluate_observations", interrupted)
    camera = _Camera()
    rig = RigMeasurement(_Robot(), {"xz": PlaneCamera(camera, pixel_size_mm=0.1)}, 35.0, SEGMENTER)
    original = camera.stop

    def stop_when_grabbed():
        while camera.grabbed < 5:
            pass
        return original()

    camera.stop = stop_when_grabbed
    with pytest.raises(KeyboardInterrupt):
        rig.measure("xz", maneuver)
    assert rig.interrupted.complete and len(rig.interrupted.frames) == 5


def test_an_error_of_the_camera_while_unwinding_never_hides_the_interrupt(maneuver):
    robot = _Robot(interrupt=True)
    camera = _Camera(fail=True, deliver=False)  # its abort() fails
    rig = RigMeasurement(robot, {"xz": PlaneCamera(camera, pixel_size_mm=0.1)}, 35.0, SEGMENTER)
    with pytest.raises(KeyboardInterrupt):
        rig.measure("xz", maneuver)
    assert robot.stops == 1 and rig.interrupted is None  # no frames came back: nothing held
    camera._stopping.set()  # end the grab thread


@pytest.mark.parametrize("spool", [True, False])
def test_a_driver_error_is_not_an_interrupt(maneuver, spool):
    from rcmcal.errors import ManeuverError

    class Refusing(_Robot):
        def execute(self, *args):
            raise ManeuverError("dry run: links 'a' and 'b' collide at sample 3")

    robot, camera = Refusing(), _Camera()
    cameras = {"xz": PlaneCamera(camera, pixel_size_mm=0.1)}
    rig = RigMeasurement(robot, cameras, 35.0, SEGMENTER, spool=spool)
    with pytest.raises(ManeuverError, match="collide"):
        rig.measure("xz", maneuver)
    assert robot.stops == 1 and rig.interrupted is None
    assert camera._stopping.is_set()  # the capture was aborted, not left running


def test_an_interrupt_without_a_spool_stops_the_robot_and_keeps_nothing(maneuver):
    """Without a spool (the study's simulator) an interrupt still stops the robot driver and
    aborts the camera; there are no frames to keep."""
    import time

    robot, camera = _Robot(interrupt=True), _Camera()
    cameras = {"xz": PlaneCamera(camera, pixel_size_mm=0.1)}
    rig = RigMeasurement(robot, cameras, 35.0, SEGMENTER, spool=False)
    original = robot.execute

    def slow_execute(*args):
        time.sleep(0.3)  # the camera grabs meanwhile
        return original(*args)

    robot.execute = slow_execute
    with pytest.raises(KeyboardInterrupt):
        rig.measure("xz", maneuver)
    assert robot.stops == 1 and rig.interrupted is None
    assert camera.grabbed == 5 and camera._stopping.is_set()
