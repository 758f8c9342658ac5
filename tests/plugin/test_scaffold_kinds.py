"""`rcmcal new-plugin --kind KIND` for each of the five kinds: the package passes
`check_plugin` and its own generated tests (pip-free: its src/ on sys.path)."""

from __future__ import annotations

import importlib
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rcmcal.cli.scaffold import KINDS
from rcmcal.testing import check_plugin

ROOT = Path(__file__).resolve().parents[2]
ARM_URDF = ROOT / "examples/rcmcal-example-arm/src/rcmcal_example_arm/urdf/example_arm.urdf"
#: The report key check_plugin gives each kind's entry named NAME.
REPORT_KEY = {
    "robot": "{}",
    "robot-driver": "robot driver {}",
    "camera-driver": "camera driver {}",
    "tracker-driver": "tracker driver {}",
    "segmenter": "segmenter {}",
}


def _scaffold(cli, tmp_path: Path, kind: str) -> tuple[str, Path]:  # noqa: ANN001
    name = f"kit-{kind}"
    urdf = ["--urdf", ARM_URDF] if kind == "robot" else []
    done = cli("new-plugin", name, "--kind", kind, *urdf, "-o", tmp_path / kind)
    assert done.code == 0, done.err
    assert f"({kind.replace('-', ' ')} {name})" in done.out
    return name, tmp_path / kind


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_scaffolds_a_plugin_that_meets_its_contract(cli, tmp_path, monkeypatch, kind):
    name, package = _scaffold(cli, tmp_path, kind)
    pyproject = (package / "pyproject.toml").read_text()
    module = "rcmcal_" + name.replace("-", "_")
    assert f'{name} = "{module}"' in pyproject and "[project.entry-points.rcmcal]" in pyproject
    monkeypatch.syspath_prepend(str(package / "src"))
    importlib.invalidate_caches()
    try:
        plugin = importlib.import_module(module)
        reports = check_plugin(plugin)
    finally:
        sys.modules.pop(module, None)
    report = reports[REPORT_KEY[kind].format(name)]
    assert report.ok and report.passed, report.summary()
    if kind != "robot":  # a stand-in driver: its cycle ran (not just built)
        assert any("ran" in line or "returned" in line for line in report.passed)


@pytest.mark.parametrize("kind", KINDS)
def test_the_generated_tests_pass_in_process(cli, tmp_path, monkeypatch, kind):
    name, package = _scaffold(cli, tmp_path, kind)
    module = "rcmcal_" + name.replace("-", "_")
    monkeypatch.syspath_prepend(str(package / "src"))
    importlib.invalidate_caches()
    (path,) = (package / "tests").glob("test_*.py")
    spec = importlib.util.spec_from_file_location(f"generated_{module}", path)
    tests = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(tests)
        ran = [f for n, f in sorted(vars(tests).items()) if n.startswith("test_")]
        for test in ran:
            test()  # each asserts; a failure fails this test
    finally:
        sys.modules.pop(module, None)
    assert len(ran) == 2


@pytest.mark.slow  # a pytest subprocess, as the author runs it
def test_the_generated_tests_of_every_kind_pass(cli, tmp_path):
    packages = [_scaffold(cli, tmp_path, kind)[1] for kind in KINDS]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(str(p / "src") for p in packages)}
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:randomly"]
        + [str(p / "tests") for p in packages],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert f"{2 * len(KINDS)} passed" in done.stdout


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--kind", "segmenter", "--urdf", "arm.urdf"], "--urdf is for --kind robot only"),
        (["--kind", "tracker-driver", "--mount", "tool0"], "--mount is for --kind robot only"),
        ([], "--kind robot needs --urdf"),
        (["--kind", "camera-driver", "-o", "."], "not empty"),
    ],
)
def test_bad_scaffold_input_is_one_line_exit_2(cli, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "occupied").write_text("x")
    done = cli("new-plugin", "kit-x", *argv)
    assert done.code == 2 and message in done.err and len(done.err_lines) == 1, done.err


def test_a_used_name_of_the_kind_is_refused(cli, tmp_path):
    done = cli("new-plugin", "sim", "--kind", "tracker-driver", "-o", tmp_path / "p")
    assert done.code == 2 and "tracker driver named 'sim' is already registered" in done.err
    assert not (tmp_path / "p").exists()


def test_the_scaffold_reads_a_regular_urdf_file_only(cli, tmp_path):
    fifo = tmp_path / "arm.urdf"
    os.mkfifo(fifo)  # a read would block forever
    done = cli("new-plugin", "kit-arm", "--urdf", fifo, "-o", tmp_path / "p")
    assert done.code == 2 and len(done.err_lines) == 1 and "Traceback" not in done.err
    assert not (tmp_path / "p").exists()
