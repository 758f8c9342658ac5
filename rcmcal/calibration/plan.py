"""The plan of one calibration: every name already resolved into what the loop runs.

``rcmcal calibrate`` turns its arguments into one :class:`CalibrationPlan` (robot, protocol,
loop settings, and the measurement source: on a rig, the robot driver, a camera per plane with
its camera model or pixel size, the segmenter and the joint limits) and hands it down; nothing
below the command looks a name up or reads the command line::

    plan = CalibrationPlan(setup, protocol, GeometricMeasurement(setup, physical))
    result = plan.run()
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Generic, TypeVar

from rcmcal.analysis.protocol import Protocol
from rcmcal.calibration.loop import CalibrationResult, LoopSettings, ReportLine, run_calibration
from rcmcal.calibration.measure import MeasurementSource
from rcmcal.robot.limits import JointLimits
from rcmcal.robot.setup import RobotSetup

SourceT = TypeVar("SourceT", bound=MeasurementSource)


@dataclass(frozen=True)
class CalibrationPlan(Generic[SourceT]):
    """One calibration, resolved. Generic in its source's type: ``rcmcal calibrate``'s plan is a
    ``CalibrationPlan[RigMeasurement]``, whose source it opens, describes and keeps the
    interrupted frames of.

    Attributes:
        setup: the robot; its model is the starting software model.
        protocol: steps, maneuver and tolerance (the stop rule and the least-squares weights).
        source: where each plane's measurement comes from (a rig's robot driver, cameras and
            segmenter; the exact geometry of a hidden robot; ...).
        settings: update method, iteration limit, step bounds (mm, degrees).
    """

    setup: RobotSetup
    protocol: Protocol
    source: SourceT
    settings: LoopSettings = field(default_factory=LoopSettings)

    @property
    def joint_limits(self) -> JointLimits | None:
        """The limits beyond the URDF's every maneuver keeps (the source's; None: none)."""
        return self.source.joint_limits

    def run(self, progress: ReportLine | None = None) -> CalibrationResult:
        """Run the adjust-test loop (:func:`rcmcal.calibration.loop.run_calibration`)."""
        return run_calibration(self.setup, self.protocol, self.source, self.settings, progress)
