"""Calibration: the plan (:mod:`.plan`), the loop (:mod:`.loop`), the update methods
(:mod:`.update`), the one safety envelope (:mod:`.safety`), the measurement seam
(:mod:`.measure`; the frame-measurement source that implements it on a rig or a simulator is
:class:`rcmcal.drivers.rig_session.RigMeasurement`) and the likely-cause diagnosis
(:mod:`.diagnosis`).

The entry point::

    from rcmcal.calibration import CalibrationPlan, GeometricMeasurement, LoopSettings

    plan = CalibrationPlan(setup, protocol, GeometricMeasurement(setup, physical),
                           LoopSettings(method="gauss-newton"))
    result = plan.run()
"""

from rcmcal.calibration.diagnosis import likely_causes
from rcmcal.calibration.loop import (
    CalibrationLoop,
    CalibrationResult,
    LoopSettings,
    Measurement,
    parameter_table,
    run_calibration,
)
from rcmcal.calibration.measure import GeometricMeasurement, MeasurementSource, PlaneReading
from rcmcal.calibration.plan import CalibrationPlan
from rcmcal.calibration.safety import (
    MAX_STEP_DEG,
    MAX_STEP_MM,
    StepBounds,
    UnsafeUpdateError,
    check_update,
    verified_urdf,
)
from rcmcal.calibration.update import (
    METHODS,
    PlaneResidual,
    gauss_newton_step,
    rules_update,
    rules_updates,
)

__all__ = [
    "MAX_STEP_DEG",
    "MAX_STEP_MM",
    "METHODS",
    "CalibrationLoop",
    "CalibrationPlan",
    "CalibrationResult",
    "GeometricMeasurement",
    "LoopSettings",
    "Measurement",
    "MeasurementSource",
    "PlaneResidual",
    "PlaneReading",
    "StepBounds",
    "UnsafeUpdateError",
    "check_update",
    "gauss_newton_step",
    "likely_causes",
    "parameter_table",
    "rules_update",
    "rules_updates",
    "run_calibration",
    "verified_urdf",
]
