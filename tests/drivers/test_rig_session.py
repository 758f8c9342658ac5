"""A robot driver and a camera per plane, composed into the loop's measurement source."""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.calibration import LoopSettings, run_calibration
from rcmcal.drivers.frames import CameraDeviceError
from rcmcal.drivers.rig import CameraChoice, RobotChoice
from rcmcal.drivers.rig_session import PlaneCamera, RigMeasurement
from rcmcal.errors import RcmcalError
from rcmcal.plugin.manager import default_registry
from rcmcal.plugin.resolve import build_rig_measurement, make_segmenter

#: Smaller frames than the paper's camera (the needle still spans about 10 px): quicker tests.
SMALL = {"width": 2000, "height": 1500, "pixel_size_mm": 0.032}


def _sim_cameras(setup, **options):
    return {p.name: CameraChoice("sim", {**SMALL, **options}) for p in setup.plane_specs}


def _rig(setup, robot, cameras):
    """The rig of these driver choices, as ``rcmcal calibrate`` builds it."""
    registry = default_registry()
    return build_rig_measurement(
        setup, registry, robot, cameras, make_segmenter("opencv", registry)
    )


@pytest.mark.slow
def test_sim_robot_and_sim_cameras_calibrate(eye5dof):
    from rcmcal.analysis.analyzer import analyse
    from rcmcal.analysis.protocol import build_protocol

    protocol = build_protocol(analyse(eye5dof))
    source = _rig(eye5dof, RobotChoice("sim", {"seed": 3}), _sim_cameras(eye5dof))
    with source:
        result = run_calibration(eye5dof, protocol, source, LoopSettings())
    assert result.converged and result.maneuvers == {"xz": 2, "xy": 2}
    truth = source.truth()
    for name in eye5dof.instrument_parameters:  # the hidden assembly, found through frames only
        assert result.software.values[name] == pytest.approx(truth.values[name], abs=2e-5)
        assert truth.values[name] != eye5dof.model.values[name]


@pytest.mark.slow
def test_the_dry_run_robot_feeds_the_sim_cameras(eye5dof):
    pytest.importorskip("pybullet")
    source = _rig(eye5dof, RobotChoice("pybullet", {"seed": 3}), _sim_cameras(eye5dof))
    spec = eye5dof.plane_specs[0]
    maneuver = eye5dof.controller().maneuver(spec.name, np.asarray(spec.normal, float))
    with source:
        reading = source.measure(spec.name, maneuver)
    assert reading.details["frames_used"] == len(maneuver.q)
    lag_deg, lag_mm = (reading.details[f"tracking_error_max_{u}"] for u in ("deg", "mm"))
    assert 0 < max(lag_deg, lag_mm) and lag_deg < 0.573 and lag_mm < 10  # the physics lags a little
    assert abs(reading.rcm_to_tip_mm - 20.0) > 0.05  # the drawn assembly moves the RCM


class _Robot:
    def __init__(self):
        self.moves = 0

    def execute(self, joint_names, times_s, q):
        self.moves += 1
        return q


class _Camera:
    def __init__(self, fail=False):
        self.fail, self.state = fail, "new"

    def open(self):
        if self.fail:
            raise CameraDeviceError("no Basler camera with serial 40012345 (found: none)")
        self.state = "open"

    def close(self):
        self.state = "closed"

    def start(self):
        pass

    def frames(self):
        return iter(())

    def stop(self):
        pass

    def abort(self):
        pass


def test_nothing_moves_when_a_camera_is_absent():
    robot, good, bad = _Robot(), _Camera(), _Camera(fail=True)
    source = RigMeasurement(
        robot,
        {"xz": PlaneCamera(good, pixel_size_mm=0.016), "xy": PlaneCamera(bad, pixel_size_mm=0.016)},
        35.0,
        make_segmenter("opencv"),
    )
    with pytest.raises(CameraDeviceError, match="40012345"):
        source.open()
    assert robot.moves == 0 and good.state == "closed"


def test_a_camera_that_delivers_nothing_is_an_error(eye5dof):
    robot = _Robot()
    cameras = {"xz": PlaneCamera(_Camera(), pixel_size_mm=0.016)}
    source = RigMeasurement(robot, cameras, 35.0, make_segmenter("opencv"))
    spec = eye5dof.plane_specs[0]
    maneuver = eye5dof.controller().maneuver(spec.name, np.asarray(spec.normal, float))
    with pytest.raises(RcmcalError, match="delivered no frames"):
        source.measure("xz", maneuver)
    with pytest.raises(RcmcalError, match="no camera watches plane 'xy'"):
        source.measure("xy", maneuver)


@pytest.mark.parametrize(
    "robot, cameras, message",
    [
        (RobotChoice("nope"), None, "unknown robot driver 'nope'"),
        (RobotChoice("sim", {"sed": 1}), None, "did you mean 'seed'"),
        (RobotChoice("sim"), {"xz": CameraChoice("sim", SMALL)}, "no camera for plane xy"),
        (RobotChoice("sim"), {"yz": CameraChoice("sim", SMALL)}, "unknown plane"),
        (
            RobotChoice("sim"),
            {"xz": CameraChoice("opencv", {"source": "0"}), "xy": CameraChoice("sim")},
            "gives no scale",
        ),
    ],
)
def test_bad_driver_choices_are_one_line(eye5dof, robot, cameras, message):
    with pytest.raises(RcmcalError, match=message) as info:
        _rig(eye5dof, robot, cameras or _sim_cameras(eye5dof))
    assert "\n" not in str(info.value)


def test_the_sim_camera_needs_a_simulated_robot(eye5dof):
    from rcmcal.sim.drivers import SimCamera

    with pytest.raises(RcmcalError, match="sim or pybullet robot driver"):
        SimCamera(eye5dof, "xz", _Robot())


@pytest.mark.slow
def test_the_dry_run_calibrates_like_the_sim_robot(eye5dof):
    """The issue's bar: ``--robot-driver pybullet`` converges like ``sim`` on the same drawn
    assembly (seed), with the physics' tracking lag in the frames."""
    pytest.importorskip("pybullet")
    from rcmcal.analysis.analyzer import PlaneAnalyzer, analyse
    from rcmcal.analysis.protocol import build_protocol

    protocol = build_protocol(analyse(eye5dof))
    outcomes = {}
    for robot in ("sim", "pybullet"):
        source = _rig(eye5dof, RobotChoice(robot, {"seed": 3}), _sim_cameras(eye5dof))
        with source:
            result = run_calibration(eye5dof, protocol, source, LoopSettings())
            truth = source.truth()
        analyzer = PlaneAnalyzer(eye5dof, protocol.maneuver, software=result.software)
        outcomes[robot] = (result, analyzer.measure(truth))
    (sim, sim_true), (bullet, bullet_true) = outcomes["sim"], outcomes["pybullet"]
    assert sim.converged and bullet.converged
    assert bullet.maneuvers == sim.maneuvers == {"xz": 2, "xy": 2}
    for plane, true in bullet_true.items():  # the hidden robot's errors after calibration
        assert abs(true.position_mm) < 0.05 and abs(true.deviation_deg) < 0.1, plane
        assert abs(sim_true[plane].position_mm) < 0.05, plane
    lags = [
        max(m.evaluation.get(f"tracking_error_max_{u}", 0.0) for u in ("deg", "mm"))
        for m in bullet.measurements
    ]
    assert max(lags) > 0  # the physics did lag behind the commanded trajectory


# -- one source for every caller: a driver session, spooled or not ----------------------------


class _Declared(_Camera):
    def __init__(self, pixel_size_mm=None, camera_model=None):
        super().__init__()
        self.pixel_size_mm, self.camera_model = pixel_size_mm, camera_model


def test_a_plane_camera_is_scaled_as_its_driver_declares():
    model = object()  # the driver's own true camera file (a simulated lens)
    by_size = PlaneCamera.declared(_Declared(0.04, model), label="sim xz")
    assert (by_size.pixel_size_mm, by_size.camera_model, by_size.label) == (0.04, None, "sim xz")
    by_model = PlaneCamera.declared(_Declared(None, model))
    assert by_model.pixel_size_mm is None and by_model.camera_model is model
    with pytest.raises(RcmcalError, match="needs a camera model or a pixel size"):
        PlaneCamera.declared(_Declared())


def test_spooled_or_not_a_session_measures_the_same(eye5dof, tmp_path):
    """The study's source (a simulator session, not spooled) and calibrate's (spooled) are the
    same source: the same reading, the same progress, the spool emptied after."""
    from rcmcal.sim.world import CameraSettings, SimulatedSession, random_assembly

    spec = eye5dof.plane_specs[0]
    maneuver = eye5dof.controller().maneuver(
        spec.name, np.asarray(spec.normal, float), samples_per_cycle=12
    )
    settings = CameraSettings(1006, 759, 0.064)
    readings, ticks = {}, {}
    for spool in (False, True):  # a fresh session each: the same noise in the same frames
        session = SimulatedSession(eye5dof, random_assembly(eye5dof, 3), settings)
        source = RigMeasurement.of_session(
            session, eye5dof.needle_length_m * 1e3, make_segmenter("opencv"), spool=spool
        )
        source.spool_dir = tmp_path
        seen = ticks[spool] = []
        source.progress = lambda count, total, note, seen=seen: seen.append((count, note))
        readings[spool] = source.measure(spec.name, maneuver)
    unspooled, spooled = readings[False], readings[True]
    assert unspooled.details["frames_used"] == spooled.details["frames_used"] == len(maneuver.q)
    assert unspooled.rcm_to_tip_mm == spooled.rcm_to_tip_mm
    assert unspooled.deviation_deg == spooled.deviation_deg
    assert len(unspooled.details["timestamps_s"]) == len(maneuver.q)
    assert ticks[False] == ticks[True] and ticks[False][-1] == (
        len(maneuver.q),
        f"plane {spec.name}",
    )
    assert list(tmp_path.iterdir()) == []  # the spooled frames are removed once measured
