"""A simulated calibration through the Python API (what `rcmcal calibrate` does).

    python examples/api_simulated_calibration.py [ROBOT] [--perturb d5=1.5,o2=-1] [-o out.urdf]

The physical robot is the nominal one plus ``--perturb`` (mm, or degrees for angles), hidden
behind the simulator's session: the loop sees it only through rendered camera frames, measured
by the OpenCV segmenter (resolved by name once, through the plugin registry).
Smaller frames than the default camera's (1600 x 1200 pixels of 0.04 mm instead of 4024 x
3036 of 0.016 mm) keep the example quick.
"""

from __future__ import annotations

import argparse

from rcmcal.analysis.analyzer import analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration import CalibrationPlan, LoopSettings, parameter_table
from rcmcal.drivers.rig_session import RigMeasurement
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot
from rcmcal.sim.scene import CameraSettings
from rcmcal.sim.world import SimulatedSession, parse_perturbation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robot", nargs="?", default="eye5dof")
    parser.add_argument("--perturb", default="d5=1.5,o2=-1.0", help="NAME=VALUE,... (mm, deg)")
    parser.add_argument("--width", type=int, default=1600)
    parser.add_argument("--height", type=int, default=1200)
    parser.add_argument("--pixel-size-mm", type=float, default=0.04, help="at the plane")
    parser.add_argument("-o", "--output", help="write the calibrated URDF")
    args = parser.parse_args()

    setup = resolve_robot(args.robot, default_registry().robots)
    protocol = build_protocol(
        analyse(setup)
    )  # or rcmcal.analysis.protocol_io.load_protocol("p.yaml")

    camera = CameraSettings(args.width, args.height, args.pixel_size_mm)
    session = SimulatedSession(setup, parse_perturbation(setup, args.perturb), camera)
    segmenter = default_registry().segmenter("opencv").factory()
    # the one frame-measurement source, `rcmcal calibrate`'s, over the simulator's session
    source = RigMeasurement.of_session(session, setup.needle_length_m * 1e3, segmenter)
    settings = LoopSettings(method="gauss-newton")  # the tolerance is the protocol's
    result = CalibrationPlan(setup, protocol, source, settings).run(progress=print)

    print(f"converged: {result.converged} ({result.stop_reason}); maneuvers {result.maneuvers}")
    for plane, error in result.final.items():
        print(
            f"final {plane}: position error {error.position_error_mm:+.3f} mm, "
            f"deviation {error.deviation_deg:+.3f} deg"
        )
    instrument = protocol.instrument_parameters
    for name, row in parameter_table(setup, result.software, instrument).items():
        print(f"{name:>6}: {row['nominal']:9.3f} -> {row['calibrated']:9.3f} {row['unit']}")
    if args.output:
        with open(args.output, "w", encoding="utf-8") as file:
            file.write(result.software.to_xml())  # the calibrated URDF
        print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
