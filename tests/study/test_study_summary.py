"""The study's columnar summary and report (:meth:`ResultStore.read_columns`) give the same
document and the same HTML as the row-dict implementation they replaced
(``tests/study_reference.py``), on synthetic rows written through the store; and the store's
streamed reading (torn line, seeds outside the study, the worst rows read back whole)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rcmcal.documents import to_json_text
from rcmcal.study.report import render_report
from rcmcal.study.store import ResultStore, StudyColumns
from rcmcal.study.summary import summarise
from tests import study_reference as reference

PLANES = ("xz", "xy")
DRAWN = ("drawn_d5_mm", "drawn_theta6_deg", "drawn_a2_mm")
CAUSES = ("diverged", "unexplained_error", "iteration_limit", "false_convergence", "error")


def synthetic_rows(n: int, seed: int = 0, failures: float = 0.3) -> list[dict]:
    """Rows shaped as ``run_sample`` writes them: successes and failures of every kind, an
    unknown cause, error rows without residuals, ties in the residuals (mm, deg, s)."""
    rng = np.random.default_rng(seed)
    rows = []
    for s in range(n):
        fail = rng.random() < failures
        row: dict = {"seed": s}
        cause = str(rng.choice(CAUSES + ("odd_cause",))) if fail else "none"
        row.update(success=int(not fail), converged=int(not fail or rng.random() < 0.3))
        row.update(cause=cause, stop_reason=f"stopped, because {cause}, at {s}")
        # the failure's largest contributor (no draw from rng: the other columns stay as they were)
        row["cause_parameter"] = ("arm:theta6", "instrument:d5", "")[s % 3] if fail else ""
        for p in PLANES:
            row[f"maneuvers_{p}"] = math.nan if cause == "error" else int(rng.integers(1, 5))
        for p in PLANES:
            tie = s % 17 == 0  # several rows at exactly the same residual
            pos = 0.25 if tie else float(rng.normal(0, 0.3 if fail else 0.1))
            dev = 0.5 if tie else float(rng.normal(0, 0.5))
            row[f"true_position_mm_{p}"] = math.nan if cause == "error" else pos
            row[f"true_deviation_deg_{p}"] = math.nan if cause == "error" else dev
        for k in DRAWN:
            row[k] = float(rng.uniform(-2, 2))
        row["elapsed_s"] = float(rng.uniform(0.02, 0.2))
        rows.append(row)
    return rows


META = {
    "robot": "eye5dof",
    "urdf_checksum": "0123456789abcdef",
    "protocol_digest": "fedcba9876543210",
    "settings": {
        "model": "fast",
        "method": "gauss-newton",
        "tolerance": {"position_mm": 0.5, "deviation_deg": 1.0},
    },
    "tolerances": {"parameters": {"d5": {"distribution": "uniform", "half_width": 2.0}}},
}


def _store(tmp_path, rows, chunk=7) -> ResultStore:
    """Rows appended in shuffled chunks (finish order), plus a torn last line."""
    store = ResultStore(tmp_path / "study")
    order = np.random.default_rng(1).permutation(len(rows))
    for i in range(0, len(rows), chunk):
        store.append([rows[j] for j in order[i : i + chunk]])
    store.close()
    with store.samples_path.open("a") as handle:
        handle.write("12345,1,1,no")  # torn: a kill mid-write
    return store


def _reference(store: ResultStore, wanted: range, mm=0.5, deg=1.0):
    rows = sorted((r for r in store.iter_rows() if r["seed"] in wanted), key=lambda r: r["seed"])
    summary = reference.summarise(rows, PLANES, mm, deg)
    return summary, rows


@pytest.mark.parametrize(("n", "failures"), [(300, 0.3), (240, 0.01), (40, 1.0)])
def test_columnar_summary_equals_the_row_dict_summary(tmp_path, n, failures):
    rows = synthetic_rows(n, seed=n, failures=failures)
    store = _store(tmp_path, rows)
    wanted = range(5, n - 3)  # rows of other seeds on disk are not the study's
    old, _ = _reference(store, wanted)
    new = summarise(store.read_columns(wanted), PLANES, 0.5, 1.0)
    assert to_json_text(new) == to_json_text(old)
    assert new["samples"] == len(wanted)
    assert new["failures"].get("odd_cause", 0) == sum(
        r["cause"] == "odd_cause" for r in rows if r["seed"] in wanted
    )
    assert len(new["worst"]) == 5


@pytest.mark.slow
def test_columnar_report_equals_the_row_dict_report(tmp_path):
    store = _store(tmp_path, synthetic_rows(200, seed=3))
    wanted = range(200)
    old_summary, rows = _reference(store, wanted)
    columns = store.read_columns(wanted)
    new_summary = summarise(columns, PLANES, 0.5, 1.0)
    new = render_report(META, new_summary, columns)
    assert new == reference.render_report(META, old_summary, rows)
    assert "data:image/png;base64" in new


def test_summary_of_rows_in_memory_equals_the_one_read_from_disk(tmp_path):
    rows = synthetic_rows(120, seed=4)
    store = _store(tmp_path, rows)
    from_disk = summarise(store.read_columns(), PLANES, 0.5, 1.0)
    assert to_json_text(summarise(rows, PLANES, 0.5, 1.0)) == to_json_text(from_disk)
    assert json.loads(to_json_text(from_disk))["samples"] == 120


def test_columns_are_compact_sorted_and_read_the_worst_rows_back_whole(tmp_path):
    rows = synthetic_rows(50, seed=5)
    store = _store(tmp_path, rows)
    columns = store.read_columns(range(10, 40))
    assert isinstance(columns, StudyColumns) and len(columns) == 30
    assert list(columns.seed) == list(range(10, 40))  # seed order, whatever the finish order
    assert columns.column("success").dtype == np.float64
    assert "stop_reason" not in columns.numeric  # text is not kept per row
    assert np.isnan(columns.column("no_such_column")).all()
    [row] = columns.rows([3])
    assert row == next(r for r in store.iter_rows() if r["seed"] == 13)


def test_a_torn_last_line_is_cut_in_place_and_the_seeds_read(tmp_path):
    store = _store(tmp_path, synthetic_rows(30, seed=6))
    text = store.samples_path.read_text()
    assert not text.endswith("\n")
    assert store.done_seeds() == set(range(30))
    repaired = store.samples_path.read_text()
    assert repaired == text[: text.rfind("\n") + 1]
    assert store.done_seeds() == set(range(30))  # a whole file is left as it is
    assert store.samples_path.read_text() == repaired


def test_empty_store_reads_as_no_rows(tmp_path):
    store = ResultStore(tmp_path / "none")
    columns = store.read_columns(range(10))
    assert len(columns) == 0 and store.done_seeds() == set()
    assert summarise(columns, PLANES, 0.5, 1.0)["samples"] == 0
