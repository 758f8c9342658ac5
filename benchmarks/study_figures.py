"""Write a study's report figures as PNG files (for docs/study.md). Prints one JSON document.

Run: ``python benchmarks/study_figures.py STUDY_DIR OUT_DIR PREFIX``.
"""

from __future__ import annotations

import base64
import json
import sys
from pathlib import Path

from rcmcal.study.report import figures
from rcmcal.study.store import ResultStore


def main() -> None:
    study, out, prefix = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
    store = ResultStore(study)
    meta = store.read_meta()
    summary = json.loads((study / "summary.json").read_text())
    rows = store.read_rows()
    written = []
    for name, data in figures(
        rows, list(summary["maneuvers"]), summary, meta["settings"]["tolerance"]
    ).items():
        path = out / f"{prefix}-{name}.png"
        path.write_bytes(base64.b64decode(data))
        written.append(str(path))
    print(json.dumps({"written": written}))


if __name__ == "__main__":
    main()
