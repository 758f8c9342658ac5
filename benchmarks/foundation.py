"""Timing of the foundation: perturbed-model construction and IK per maneuver sample.

Prints one JSON document. Run: ``python benchmarks/foundation.py``.
"""

from __future__ import annotations

import json
import platform
import time

from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot


def best_of(fn, repeats: int = 5, number: int = 1) -> float:  # noqa: ANN001
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def main() -> None:
    results = {"python": platform.python_version(), "machine": platform.machine(), "robots": {}}
    for name in ("eye5dof", "vs060"):
        setup = resolve_robot(name, default_registry().robots)
        parameter = setup.canonical(setup.spec.instrument_parameters[0])
        perturb_s = best_of(lambda: setup.model.with_deltas({parameter: 1e-3}), number=200)
        controller = setup.controller()
        spec = setup.plane_specs[0]
        maneuver = controller.maneuver(spec.name, spec.normal)
        solved = len({round(float(a), 15) for a in maneuver.angles_rad})
        maneuver_s = best_of(lambda: controller.maneuver(spec.name, spec.normal))
        fk_s = best_of(lambda: setup.needle.states(maneuver.q), number=20)
        results["robots"][name] = {
            "parameters": len(setup.model.parameters),
            "perturbed_model_us": round(perturb_s * 1e6, 1),
            "maneuver_samples": len(maneuver.q),
            "ik_solves": solved,
            "maneuver_ms": round(maneuver_s * 1e3, 2),
            "ik_per_sample_us": round(maneuver_s / solved * 1e6, 1),
            "fk_per_sample_us": round(fk_s / len(maneuver.q) * 1e6, 2),
        }
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
