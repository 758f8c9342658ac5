"""The calibration protocol of a robot through the Python API (what `rcmcal protocol` does).

    python examples/api_protocol.py [ROBOT] [-o protocol.yaml]

ROBOT is a registered name (default eye5dof), a URDF path or a YAML robot spec. Prints which
parameter moves the RCM or tilts the needle in which plane, and the steps of the protocol.
"""

from __future__ import annotations

import argparse

from rcmcal.analysis.analyzer import AnalysisSettings, Tolerance, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.analysis.protocol_io import dump_yaml
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robot", nargs="?", default="eye5dof")
    parser.add_argument("-o", "--output", help="write the protocol (YAML)")
    args = parser.parse_args()

    setup = resolve_robot(args.robot, default_registry().robots)  # SI inside: m, rad
    settings = AnalysisSettings()  # the paper's maneuver: +-6 deg, 5 mm / 1 deg ablation steps
    tolerance = Tolerance(position_mm=0.5, deviation_deg=1.0)
    analysis = analyse(setup, settings, tolerance)
    protocol = build_protocol(analysis, tolerance)  # a typed Protocol, mm and degrees

    planes = protocol.plane_names
    print(f"{protocol.robot}: {protocol.dof} joints, planes {' and '.join(planes)}")
    affecting = [
        parameter
        for parameter in protocol.parameters
        if any(parameter.effects[p].cls != "none" for p in planes)
    ]
    print(f"{len(affecting)} of {len(protocol.parameters)} parameters affect the RCM;")
    print("the instrument parameters (+delta on the physical robot, software nominal):")
    for parameter in (p for p in affecting if p.instrument):
        effects = parameter.effects
        cells = " ".join(
            f"{effects[p].position_mm:+8.3f} mm {effects[p].deviation_deg:+7.3f} deg"
            for p in planes
        )
        print(f"  {parameter.display:<12} {cells}")
    show = protocol.display
    for step in protocol.steps:
        print(
            f"step {step.plane}: position <- {', '.join(map(show, step.position)) or '-'}; "
            f"deviation <- {', '.join(map(show, step.deviation)) or '-'}"
        )
    for warning in protocol.warnings:
        print(f"warning: {warning}")
    if args.output:
        with open(args.output, "w", encoding="utf-8") as file:
            file.write(dump_yaml(protocol))
        print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
