"""``rcmcal study``: reproducibility by seed, resume after a kill, an external Dask scheduler,
bad input (one line, exit 2), and the summary's statistics."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from rcmcal.study.fast_model import PlaneNoise, load_fast_model  # noqa: E402
from rcmcal.study.fit import fit_fast_model  # noqa: E402
from rcmcal.study.runner import cause_of, run_sample  # noqa: E402
from rcmcal.study.store import ResultStore  # noqa: E402
from rcmcal.study.summary import first_order_index, wilson_interval  # noqa: E402
from rcmcal.study.tolerances import default_tolerances, draw_assembly  # noqa: E402

#: A small camera with the paper's field of view (64 x 49 mm), to keep rendering cheap.
SMALL_CAMERA = ("--width", "503", "--height", "380", "--pixel-size-mm", "0.128")


def _without_time(row: dict) -> dict:
    return {k: v for k, v in row.items() if k != "elapsed_s"}


def _same_rows(a: dict, b: dict) -> bool:
    """Equal rows, NaN equal to NaN."""
    if a.keys() != b.keys():
        return False
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y):
            continue
        if x != y:
            return False
    return True


# -- tolerances and the draw ------------------------------------------------------------


def test_assembly_is_a_function_of_its_seed_within_the_tolerances(eye5dof):
    tolerances = default_tolerances(eye5dof)
    a, b, c = (
        draw_assembly(tolerances, 7),
        draw_assembly(tolerances, 7),
        draw_assembly(tolerances, 8),
    )
    assert a.errors == b.errors and a.errors != c.errors
    for t in tolerances:
        if t.distribution == "uniform":
            assert abs(a.errors[t.name]) <= t.size
    assert {t.parameter for t in tolerances} >= set(eye5dof.instrument_parameters)


def test_fast_sample_is_reproducible_and_independent_of_order(fast_config):
    first = [_without_time(run_sample(fast_config, s)) for s in (3, 4)]
    again = [_without_time(run_sample(fast_config, s)) for s in (4, 3)][::-1]
    assert all(_same_rows(a, b) for a, b in zip(first, again))
    assert first[0]["drawn_d5_mm"] != first[1]["drawn_d5_mm"]


@pytest.fixture(scope="module")
def render_study(tmp_path_factory):
    """A one-sample render study (seed 5) on the small camera."""
    from rcmcal.cli.main import main

    out = tmp_path_factory.mktemp("render") / "study"
    argv = ["study", "eye5dof", "--samples", "1", "--seed", "5", "-o", str(out), "--model",
            "render", *SMALL_CAMERA, "--json"]  # fmt: skip
    assert main(argv) == 0
    return out


@pytest.mark.slow
def test_render_sample_equals_the_calibrate_run_of_its_replay(cli, render_study):
    out = render_study
    [row] = ResultStore(out).read_rows()
    replay = cli("study", "eye5dof", "-o", out, "--replay", "5", "--json")
    assert replay.code in (0, 1), replay.err
    doc = json.loads(replay.out)
    assert row["seed"] == 5
    for plane, n in doc["maneuvers"].items():
        assert row[f"maneuvers_{plane}"] == n
        true = doc["simulation"]["true_final"][plane]
        assert row[f"true_position_mm_{plane}"] == pytest.approx(
            true["position_error_mm"], abs=1e-9
        )
        assert row[f"true_deviation_deg_{plane}"] == pytest.approx(true["deviation_deg"], abs=1e-9)
    assert bool(row["converged"]) == doc["converged"]
    assert (out / "replay_5.html").is_file() and (out / "replay_5.urdf").is_file()


@pytest.mark.slow
def test_fast_model_fitted_for_a_camera_agrees_with_its_render(cli, render_study, tmp_path):
    model = Path(__file__).parents[1] / "data" / "fast_model_503x380.yaml"
    r = cli("study", "eye5dof", "--samples", "1", "--seed", "5", "-o", tmp_path / "fast",
            "--fast-model", model, *SMALL_CAMERA, "--json")  # fmt: skip
    assert r.code == 0, r.err
    [fast] = ResultStore(tmp_path / "fast").read_rows()
    [render] = ResultStore(render_study).read_rows()
    assert fast["success"] == render["success"]
    for plane in ("xz", "xy"):
        assert fast[f"maneuvers_{plane}"] == render[f"maneuvers_{plane}"]
        # the camera's bias (0.016 mm; 0.25 mm before the hub face's near rows) reaches both
        assert fast[f"true_position_mm_{plane}"] == pytest.approx(
            render[f"true_position_mm_{plane}"], abs=0.01
        )


# -- the command -------------------------------------------------------------------------


@pytest.mark.slow
def test_study_writes_rows_summary_and_report(cli, tmp_path):
    r = cli("study", "eye5dof", "--samples", "4", "-o", tmp_path / "s", "--json")
    assert r.code == 0, r.err
    doc = json.loads(r.out)
    rows = ResultStore(tmp_path / "s").read_rows()
    assert sorted(row["seed"] for row in rows) == [0, 1, 2, 3]
    assert doc["samples"] == 4
    assert doc["success_rate"] == pytest.approx(np.mean([row["success"] for row in rows]))
    low, high = doc["success_ci"]
    assert 0 <= low <= doc["success_rate"] <= high <= 1
    for plane in ("xz", "xy"):
        counts = [row[f"maneuvers_{plane}"] for row in rows]
        assert doc["maneuvers"][plane]["max"] == max(counts)
        assert doc["maneuvers"][plane]["mean"] == pytest.approx(np.mean(counts))
        assert {"position_mm_p95", "deviation_deg_p95"} <= set(doc["residual"][plane])
    assert sum(doc["failures"].values()) == 4 - sum(row["success"] for row in rows)
    html = (tmp_path / "s" / "report.html").read_text()
    assert "Which tolerance drives failures" in html and "data:image/png;base64" in html
    assert json.loads((tmp_path / "s" / "summary.json").read_text())["samples"] == 4


@pytest.mark.slow
def test_study_on_an_external_scheduler(cli, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tcp://",
        dashboard_address=":0",
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")  # a real socket, as on a cluster
        r = cli("study", "eye5dof", "--samples", "3", "-o", tmp_path / "s",
                "--scheduler", cluster.scheduler_address, "--json")  # fmt: skip
    assert r.code == 0, r.err
    assert json.loads(r.out)["samples"] == 3
    assert len(ResultStore(tmp_path / "s").read_rows()) == 3


@pytest.mark.slow
def test_resume_after_a_kill_loses_nothing_on_disk(cli, tmp_path):
    out = tmp_path / "killed"
    argv = [
        sys.executable,
        "-m",
        "rcmcal",
        "study",
        "eye5dof",
        "--samples",
        "60",
        "-o",
        str(out),
        "--json",
    ]
    proc = subprocess.Popen(
        argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    csv = out / "samples.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if csv.is_file() and csv.read_text().count("\n") >= 4:
            break
        time.sleep(0.05)
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {r["seed"]: r for r in ResultStore(out).read_rows()}
    assert before, "the killed study wrote no rows"
    with csv.open("a") as handle:
        handle.write("999,1,1,no")  # a torn last line, as a kill mid-write leaves
    r = cli("study", "eye5dof", "--samples", "60", "-o", out, "--resume", "--json")
    assert r.code == 0, r.err
    after = ResultStore(out).read_rows()
    seeds = [row["seed"] for row in after]
    assert sorted(seeds) == list(range(60))  # each once: none redone, none lost
    for row in after:
        if row["seed"] in before:
            assert _same_rows(row, before[row["seed"]])
    assert json.loads(r.out)["samples"] == 60


# -- bad input: one line, exit 2 --------------------------------------------------------


def _one_line_error(r, *words: str) -> None:
    assert r.code == 2
    assert len(r.err_lines) == 1, r.err
    assert "Traceback" not in r.err
    for word in words:
        assert word in r.err


def test_unknown_parameter_in_tolerances(cli, tmp_path):
    tol = tmp_path / "tol.yaml"
    tol.write_text("parameters:\n  nonsense: {distribution: normal, sigma: 0.1}\n")
    _one_line_error(
        cli("study", "eye5dof", "--samples", "2", "-o", tmp_path / "s", "--tolerances", tol),
        "nonsense",
    )


def test_negative_sigma(cli, tmp_path):
    tol = tmp_path / "tol.yaml"
    tol.write_text("parameters:\n  d5: {distribution: normal, sigma: -0.1}\n")
    _one_line_error(
        cli("study", "eye5dof", "--samples", "2", "-o", tmp_path / "s", "--tolerances", tol),
        "sigma",
    )


@pytest.mark.parametrize("n", ["0", "-3"])
def test_fewer_than_one_sample(cli, tmp_path, n):
    _one_line_error(cli("study", "eye5dof", "--samples", n, "-o", tmp_path / "s"), "--samples")


def test_unreachable_scheduler_names_its_address(cli, tmp_path):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    r = cli("study", "eye5dof", "--samples", "2", "-o", tmp_path / "s", "--scheduler", address)
    _one_line_error(r, address)


@pytest.mark.slow
def test_resume_refuses_another_protocol_or_robot(cli, tmp_path):
    out = tmp_path / "s"
    assert cli("study", "eye5dof", "--samples", "1", "-o", out, "--json").code == 0
    _one_line_error(
        cli("study", "eye5dof", "--samples", "2", "-o", out, "--resume", "--tolerance-mm", "0.3"),
        "--resume",
    )
    meta = json.loads((out / "study.json").read_text())
    meta["robot"] = "vs060"
    (out / "study.json").write_text(json.dumps(meta))
    _one_line_error(
        cli("study", "eye5dof", "--samples", "2", "-o", out, "--resume"), "another robot"
    )
    _one_line_error(cli("study", "eye5dof", "--samples", "2", "-o", out), "--resume")


# -- statistics and the fast model ------------------------------------------------------


def test_wilson_interval_contains_the_rate_and_narrows():
    for wins, n in ((0, 10), (7, 10), (10, 10), (70, 100)):
        low, high = wilson_interval(wins, n)
        assert 0 <= low <= wins / n <= high <= 1
    assert np.diff(wilson_interval(70, 100)) < np.diff(wilson_interval(7, 10))
    low, high = wilson_interval(0, 10)
    assert low == 0 and 0.2 < high < 0.35  # the rule of three's neighbourhood


def test_first_order_index_finds_the_driving_parameter():
    rng = np.random.default_rng(0)
    x, other = rng.uniform(-1, 1, 400), rng.uniform(-1, 1, 400)
    fail = (np.abs(x) > 0.6).astype(float)
    assert first_order_index(np.abs(x), fail) > 0.5
    assert first_order_index(other, fail) < 0.05


def test_fit_separates_the_per_calibration_offset_from_the_per_maneuver_noise():
    rng = np.random.default_rng(1)
    residuals = []
    for seed in range(300):
        offset = rng.normal(0.1, 0.2)  # persists over one calibration's maneuvers
        for _ in range(3):
            exact_deg = rng.uniform(-6, 6)
            residuals.append(
                {"seed": seed, "plane": "xz", "position_mm": offset + rng.normal(0, 0.05),
                 "deviation_deg": float(rng.normal(-0.2, 0.3)) + 0.05 * exact_deg,
                 "exact_deviation_deg": exact_deg, "exact_position_mm": rng.uniform(-2, 2)}
            )  # fmt: skip
    noise = fit_fast_model(residuals, {"width": 1}, {}).noise("xz")
    assert noise.position_bias_mm == pytest.approx(0.1, abs=0.04)
    assert noise.position_sigma_mm == pytest.approx(0.05, rel=0.1)
    assert noise.position_sample_sigma_mm == pytest.approx(0.2, rel=0.15)
    assert noise.deviation_sigma_deg == pytest.approx(0.3, rel=0.1)
    assert noise.deviation_gain == pytest.approx(0.05, abs=0.01)
    assert abs(noise.position_gain) < 0.02
    assert noise.deviation_sample_sigma_deg < 0.1
    assert (
        fit_fast_model(residuals, {}, {}).noise("other")
        == fit_fast_model(residuals, {}, {}).default
    )


def test_fast_model_noise_has_its_fitted_spread():
    from rcmcal.study.fast_model import FastModel

    noise = PlaneNoise(position_bias_mm=0.2, position_sigma_mm=0.1, deviation_sigma_deg=0.5,
                       deviation_sample_sigma_deg=0.3)  # fmt: skip
    model = FastModel({}, {"xz": noise}, PlaneNoise(), {})
    rng = np.random.default_rng(2)
    offsets = [model.sample_offsets("xz", rng) for _ in range(2000)]
    assert np.mean([o[0] for o in offsets]) == pytest.approx(0.2, abs=1e-9)
    assert np.std([o[1] for o in offsets]) == pytest.approx(0.3, rel=0.1)
    draws = np.array([model.measure("xz", 20.0, 1.0, rng, (0.2, 0.0)) for _ in range(2000)])
    assert draws[:, 0].mean() == pytest.approx(20.2, abs=0.01)
    assert draws[:, 1].std() == pytest.approx(0.5, rel=0.1)


def test_stop_reasons_map_to_causes():
    assert cause_of("within tolerance") == "none"
    assert cause_of("the error grew on two consecutive iterations") == "diverged"
    assert cause_of("iteration limit reached") == "iteration_limit"
    assert (
        cause_of("the instrument parameters cannot explain the measurements") == "unexplained_error"
    )


@pytest.mark.slow
def test_dask_is_imported_only_by_a_study():
    code = (
        "import sys, rcmcal.cli.parser; rcmcal.cli.parser.build_parser(); "
        "print(any(m.split('.')[0] in ('dask', 'distributed') for m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


def test_refit_from_the_shipped_residuals_gives_the_shipped_constants(cli, tmp_path):
    import yaml

    shipped = Path(__file__).parents[2] / "rcmcal" / "study"
    r = cli("study-fit-model", "eye5dof", "--from-residuals",
            shipped / "fast_model_default.residuals.csv", "-o", tmp_path / "m.yaml", "--json")  # fmt: skip
    assert r.code == 0, r.err
    refit = yaml.safe_load((tmp_path / "m.yaml").read_text())
    assert refit["planes"] == load_fast_model().to_document()["planes"]
    assert refit["fit"]["samples"] == 6
