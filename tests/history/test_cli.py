"""End to end through the CLI: calibrate, verify, history; provenance on every output."""

from __future__ import annotations

import contextlib
import io
import json
import re

import pytest

from rcmcal.cli.main import main
from rcmcal.history.provenance import from_urdf

SMALL = ("--width", "640", "--height", "480", "--pixel-size-mm", "0.1")
SEEDS = ("--assembly-seed", "3", "--noise-seed", "1")


def _run(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """Two simulated calibrations of eye5dof and a verify of the first one's URDF."""
    root = tmp_path_factory.mktemp("lab")
    store = root / "history.sqlite"
    labels = ("--robot-serial", "S1", "--instrument-id", "N1", "--history", store)
    first = _run("calibrate", "eye5dof", *SEEDS, *SMALL, "-o", root / "cal.urdf",
                 "--report", root / "report.html", *labels, "--json")  # fmt: skip
    other = ("--robot-serial", "S1", "--instrument-id", "N2", "--history", store)
    second = _run("calibrate", "eye5dof", *SEEDS, *SMALL, "--max-iterations", "1", *other,
                  "--json")  # fmt: skip
    verify = _run("verify", "eye5dof", "--urdf", root / "cal.urdf", *SEEDS, *SMALL, *labels,
                  "--json")  # fmt: skip
    return root, store, first, second, verify


@pytest.mark.slow
def test_two_calibrations_and_a_verify_are_in_the_history_with_provenance(lab):
    root, store, first, second, verify = lab
    assert first[0] == 0 and second[0] in (0, 1) and verify[0] == 0, first[2] + verify[2]
    code, out, err = _run("history", "--history", store, "--json")
    assert code == 0, err
    runs = json.loads(out)["runs"]
    assert [r["kind"] for r in runs] == ["verify", "calibrate", "calibrate"]
    assert [r["id"] for r in runs] == sorted((r["id"] for r in runs), reverse=True)
    for run in runs:
        prov = run["provenance"]
        assert prov["mode"] == run["mode"] == "simulation"
        assert prov["command"].startswith(f"rcmcal {run['kind']} eye5dof")
        assert len(prov["checksums"]["description"]["sha256"]) == 64
        assert set(run["results"]) == {"xz", "xy"}
        assert run["results"]["xz"]["uncertainty"]["kind"] == "expanded"  # issue 32's U
    assert runs[0]["verdict"] == "within" and runs[0]["robot_serial"] == "S1"
    assert runs[0]["provenance"]["checksums"]["description"]["path"] == str(root / "cal.urdf")
    assert {d["role"] for d in runs[0]["devices"]} == {"robot", "camera:xz", "camera:xy"}
    assert runs[2]["provenance"] == json.loads(first[1])["provenance"]
    assert json.loads(first[1])["history"]["run_id"] == runs[2]["id"]
    by_serial = json.loads(_run("history", "--history", store, "--robot", "S1", "--json")[1])
    assert len(by_serial["runs"]) == 3
    by_needle = json.loads(_run("history", "--history", store, "--instrument", "N1", "--json")[1])
    assert [r["id"] for r in by_needle["runs"]] == [runs[0]["id"], runs[2]["id"]]
    later = _run("history", "--history", store, "--since", "2999-01-01", "--json")[1]
    assert json.loads(later)["runs"] == []


@pytest.mark.slow
def test_the_calibrated_urdf_and_the_report_name_where_they_came_from(lab):
    root, _, first, _, _ = lab
    doc = json.loads(first[1])
    text = (root / "cal.urdf").read_text()
    header = text.split("<robot", 1)[0]
    assert "SIMULATION: a simulated robot" in header
    assert doc["provenance"]["checksums"]["description"]["sha256"] in header
    assert from_urdf(text) == doc["provenance"]
    assert from_urdf(text)["command"].startswith("rcmcal calibrate eye5dof --assembly-seed 3")
    assert doc["provenance"]["seeds"] == {"assembly_seed": 3, "noise_seed": 1}
    report = (root / "report.html").read_text()
    assert re.search(r"<title>RCM calibration of eye5dof \(simulation\)</title>", report)
    assert "<h2>Provenance</h2>" in report and doc["provenance"]["utc"] in report


@pytest.mark.slow
def test_verify_runs_one_maneuver_per_plane_and_updates_nothing(lab):
    root, _, first, _, verify = lab
    doc = json.loads(verify[1])
    assert doc["verdict"] == "within" and doc["decision_rule"] == "guarded"
    assert doc["maneuvers"] == {"xz": 1, "xy": 1}
    assert doc["provenance"]["checksums"]["description"]["path"] == str(root / "cal.urdf")
    assert set(doc["simulation"]["true_final"]) == {"xz", "xy"}
    # the robot's own (nominal) description on the same physical robot is out of tolerance
    code, out, err = _run("verify", "eye5dof", *SEEDS, *SMALL, "--no-history", "--json")
    assert code == 1, err
    assert json.loads(out)["verdict"] == "out" and json.loads(out)["history"] is None


@pytest.mark.slow
def test_the_history_page_shows_a_chart_per_plane(lab, tmp_path):
    _, store, *_ = lab
    page = tmp_path / "page.html"
    code, out, err = _run("history", "--history", store, "--html", page)
    assert code == 0, err
    text = page.read_text()
    assert text.count("data:image/png;base64,") == 2  # planes xz and xy
    assert "days since the last calibration" in text
    assert "the expanded uncertainty U = k·u" in text  # the runs carry issue 32's budget
    assert "eye5dof #S1" in text and "3 runs" in out


@pytest.mark.slow
def test_an_unwritable_store_still_writes_the_urdf_with_one_warning(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file, so no folder can be made under it")
    out = tmp_path / "cal.urdf"
    store = f"{blocker}/h.sqlite"
    code, _, err = _run("calibrate", "eye5dof", *SMALL, "--max-iterations", "1", "-o", out,
                        "--history", store, "--json")  # fmt: skip
    assert code in (0, 1) and out.is_file()
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and store in warnings[0], err


def test_a_malformed_store_is_bad_input_before_any_work(cli, tmp_path):
    out = tmp_path / "cal.urdf"
    result = cli("calibrate", "eye5dof", "-o", out, "--history", "mysql://u:secret@h/db")
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert "secret" not in result.err and "Traceback" not in result.err
    assert not out.exists()


def test_history_refuses_a_bad_date_in_one_line(cli):
    result = cli("history", "--since", "yesterday")
    assert result.code == 2 and len(result.err_lines) == 1 and "ISO 8601" in result.err


def test_an_empty_history_is_an_empty_list(cli, tmp_path):
    result = cli("history", "--history", tmp_path / "none.sqlite", "--json")
    assert result.code == 0 and json.loads(result.out)["runs"] == []
    assert not (tmp_path / "none.sqlite").exists()


def test_the_tests_record_into_their_own_store(tmp_path_factory):
    import os

    assert str(tmp_path_factory.getbasetemp()) in os.environ["RCMCAL_HISTORY"]
