"""Analysis time of ``rcmcal protocol`` for each shipped robot, every parameter analysed.

Prints one JSON document: best of several runs of :func:`rcmcal.analysis.analyzer.analyse` (ablation
of every parameter in both planes + the central-difference sensitivity matrix), and of
building the protocol document. Run: ``python benchmarks/protocol.py``.
"""

from __future__ import annotations

import json
import platform
import time

from rcmcal.analysis.analyzer import analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.analysis.protocol_io import protocol_document
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot


def main(repeats: int = 3) -> None:
    results = {"python": platform.python_version(), "machine": platform.machine(), "robots": {}}
    for name in ("eye5dof", "vs060"):
        setup = resolve_robot(name, default_registry().robots)
        best, best_doc = float("inf"), float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            analysis = analyse(setup)
            mid = time.perf_counter()
            protocol_document(build_protocol(analysis))
            best, best_doc = min(best, mid - start), min(best_doc, time.perf_counter() - mid)
        planes = len(analysis.planes)
        results["robots"][name] = {
            "parameters": len(analysis.parameters),
            "planes": planes,
            "measurements": len(analysis.parameters) * planes * 3,  # ablation + two differences
            "analysis_s": round(best, 3),
            "protocol_document_s": round(best_doc, 4),
        }
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
