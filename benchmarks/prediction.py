"""The uncertainty predicted before moving (``rcmcal protocol``'s ``prediction``) against the u
measured by the maneuvers (a tracker source). Prints one JSON document.

    python benchmarks/prediction.py              # 2 robots x 3 sweeps x 6 seeds (about 70 s here)
    python benchmarks/prediction.py --seeds 2    # quicker

For eye5dof and vs060, and for three sweeps (the protocol's +-6 deg x 2; a wider +-12 deg x 2;
more repetitions, +-6 deg x 8: the two ways ``--target-uncertainty-mm`` lowers u), the protocol
is written with ``--rig`` naming the sim tracker (0.1 mm / 0.05 deg, 4 poses per sample, 2 %
dropped), and ``calibrate --protocol`` runs it with that tracker over ``--seeds`` noise seeds.
Each plane's first maneuver gives the measured u (its ``uncertainty``: the bootstrap over the
poses). Reported per robot, sweep and plane: the predicted ``u_mm`` and ``u_deg``, the measured
ones (root mean square over the seeds), and their ratio predicted / measured.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

ROBOTS = ("eye5dof", "vs060")
SWEEPS = ((6.0, 2), (12.0, 2), (6.0, 8))
RIG = """tracker:
  driver: sim
  options: {noise_mm: 0.1, noise_deg: 0.05, oversample: 4, drop_fraction: 0.02}
"""


def _json(argv: list[str]) -> dict:
    from rcmcal.cli.main import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    if code not in (0, 1, 3):
        raise SystemExit(f"rcmcal {' '.join(argv)} exited {code}")
    return json.loads(out.getvalue())


def _first_maneuvers(doc: dict) -> dict[str, dict]:
    first: dict[str, dict] = {}
    for it in doc["iterations"]:
        first.setdefault(it["plane"], it["uncertainty"])
    return first


def run(seeds: int) -> dict:
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        rig = Path(tmp) / "rig.yaml"
        rig.write_text(RIG)
        for robot in ROBOTS:
            for amplitude, repetitions in SWEEPS:
                protocol = Path(tmp) / f"{robot}-{amplitude:g}-{repetitions}.yaml"
                args = ["protocol", robot, "--amplitude-deg", str(amplitude)]
                args += ["--repetitions", str(repetitions), "--rig", str(rig)]
                predicted = _json([*args, "-o", str(protocol), "--json"])["prediction"]
                measured: dict[str, list[tuple[float, float]]] = {}
                for seed in range(1, seeds + 1):
                    doc = _json(
                        ["calibrate", robot, "--protocol", str(protocol), "--tracker-driver", "sim"]
                        + ["--tracker-option", f"seed={seed}", "--no-history", "--json"]
                        + ["-o", str(Path(tmp) / "out.urdf")]
                    )
                    for plane, u in _first_maneuvers(doc).items():
                        measured.setdefault(plane, []).append((u["u_mm"], u["u_deg"]))
                u = predicted["uncertainty"]
                for plane, values in measured.items():
                    mm = math.sqrt(sum(v[0] ** 2 for v in values) / len(values))
                    deg = math.sqrt(sum(v[1] ** 2 for v in values) / len(values))
                    results.append(
                        {
                            "robot": robot,
                            "amplitude_deg": amplitude,
                            "repetitions": repetitions,
                            "plane": plane,
                            "maneuvers": len(values),
                            "predicted_u_mm": round(u["u_mm"], 5),
                            "measured_u_mm": round(mm, 5),
                            "ratio_mm": round(u["u_mm"] / mm, 3),
                            "predicted_u_deg": round(u["u_deg"], 4),
                            "measured_u_deg": round(deg, 4),
                            "ratio_deg": round(u["u_deg"] / deg, 3),
                        }
                    )
    return {"cases": results}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6, help="noise seeds per sweep (6)")
    args = parser.parse_args()
    start = time.perf_counter()
    doc = run(args.seeds)
    ratios = [c[k] for c in doc["cases"] for k in ("ratio_mm", "ratio_deg")]
    doc["ratio_range"] = [min(ratios), max(ratios)]
    doc["seconds"] = round(time.perf_counter() - start, 1)
    print(json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
