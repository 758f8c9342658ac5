"""The calibration report: what it states, and how it looks in a real browser (Chromium)."""

from __future__ import annotations

import html
import os
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from rcmcal.analysis.analyzer import AnalysisSettings, analyse, project_maneuver
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration.loop import run_calibration
from rcmcal.calibration.measure import GeometricMeasurement, PlaneReading
from rcmcal.report.html import render_report, write_report

CHROMIUM = "/usr/bin/chromium"


class _Observed(GeometricMeasurement):
    """The exact geometry, with the observations the report draws (no images: fast)."""

    def measure(self, plane, maneuver):
        reading = super().measure(plane, maneuver)
        obs = project_maneuver(
            self.needle, maneuver, self.planes[plane], self.setup.needle_length_m
        )
        observations = {"shoulders_mm": obs.shoulders * 1e3, "directions": obs.directions}
        details = {**reading.details, "observations": observations}
        return PlaneReading(reading.rcm_to_tip_mm, reading.deviation_deg, details)


@pytest.fixture(scope="module")
def calibrated(eye5dof):
    from rcmcal.cli.commands.calibrate_output import calibration_document

    protocol = build_protocol(analyse(eye5dof, AnalysisSettings(samples_per_cycle=24)))
    physical = eye5dof.model.with_deltas({"d5.x": 1.2e-3, "o2.z": -0.7e-3})
    result = run_calibration(
        eye5dof, protocol, _Observed(eye5dof, physical), progress=lambda t: None
    )
    plan = SimpleNamespace(setup=eye5dof, protocol=protocol)
    document = calibration_document(plan, result, None, None)
    return eye5dof, protocol, result, document


def test_the_report_states_target_tolerance_and_explains_its_terms(calibrated):
    setup, protocol, result, document = calibrated
    assert result.converged
    page = render_report(setup, protocol, result, document)
    assert "Target: the RCM 20 mm from the needle tip" in page
    assert "+-0.5 mm and +-1 deg" in page
    for term in (
        "RCM-to-tip",
        "deviation",
        "<dt>o2 (mm)</dt>",
        "<dt>d5 (mm)</dt>",
        "<dt>l2 (mm)</dt>",
    ):
        assert term in page, term
    assert "Table" not in page and "Fig." not in page  # words, not the paper's numbers
    # the two before/after charts and one figure per plane, inline SVG whose text is text
    assert page.count("<svg class='figure'") == 2 + 2 and "data:image/png" not in page
    assert "<text " in page
    assert "Rehearsal" not in page


def test_a_rehearsal_says_so_in_its_title(calibrated):
    page = render_report(*calibrated, rehearsal=True)
    assert "<title>Rehearsal (dry run): RCM calibration of eye5dof</title>" in page
    assert "no real robot moved" in page
    assert "<h1>My lab</h1>" in render_report(*calibrated, title="My lab")


def test_the_report_shows_the_joint_tracking_error_the_driver_measured(calibrated):
    """A driver that reads joint states back (a dry run's, a real robot's) has its lag in each
    measurement; the report shows the largest and every maneuver's, with units."""
    from dataclasses import replace

    setup, protocol, result, document = calibrated
    assert "Joint tracking error" not in render_report(*calibrated)  # no states read back
    lags = [
        replace(m, evaluation={**m.evaluation, "tracking_error_max_deg": 0.01 * (i + 1)})
        for i, m in enumerate(result.measurements)
    ]
    lags[0] = replace(lags[0], evaluation={**lags[0].evaluation, "tracking_error_max_mm": 0.25})
    page = render_report(setup, protocol, replace(result, measurements=lags), document, None, True)
    worst = 0.01 * len(lags)
    assert "<h2>Joint tracking error</h2>" in page
    assert f"by at most {worst:.4g} deg and 0.25 mm" in page
    assert "<th>largest joint lag, deg</th><th>largest joint lag, mm</th>" in page
    plane = html.escape(lags[1].plane)
    assert f"<tr><td>2</td><td>{plane}</td><td>0.02</td><td>-</td></tr>" in page


def _chromium() -> str | None:
    found = CHROMIUM if os.access(CHROMIUM, os.X_OK) else shutil.which("chromium")
    if found is None and os.environ.get("RCMCAL_CI"):
        pytest.fail("no chromium in CI: .ci/run installs Debian's chromium (apt-get)")
    return found


def screenshot(browser: str, page: Path, folder: Path) -> np.ndarray:
    """A 1280 x 1400 px headless screenshot of ``page`` (BGR), taken in a fresh profile."""
    import cv2

    shot = folder / (page.stem + ".png")
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--hide-scrollbars", f"--user-data-dir={folder / 'profile'}"]  # fmt: skip
    done = subprocess.run(
        [browser, *flags, f"--screenshot={shot}", "--window-size=1280,1400", page.as_uri()],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert shot.is_file() and shot.stat().st_size > 0, done.stderr[-2000:]
    image = cv2.imread(str(shot))
    assert image.shape[:2] == (1400, 1280)
    return image


def test_the_report_renders_in_chromium(calibrated, tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip(f"no Chromium ({CHROMIUM} absent, none on PATH): the browser check needs it")
    page = write_report(tmp_path / "report.html", *calibrated)
    image = screenshot(browser, page, tmp_path)
    red = _share(image, (0x2B, 0x39, 0xC0))  # BGR of the figures' "before" red
    green = _share(image, (0x49, 0x84, 0x1E))  # and "after" green
    # above the fold: the summary's "before" bars (errors of several tolerances) fill an area,
    # and the "after" marks are drawn too (legend swatches, lines, RCM points)
    assert red > 0.005 and green > 0.0002, (red, green)
    dark = float((image.min(axis=2) < 100).mean())  # text and lines
    assert 0.005 < dark < 0.5, dark  # neither blank nor a black page
    if os.environ.get("RCMCAL_REPORT_SHOT"):  # a copy to look at
        Path(os.environ["RCMCAL_REPORT_SHOT"]).write_bytes((tmp_path / "report.png").read_bytes())


def _share(image: np.ndarray, bgr: tuple[int, int, int], tolerance: int = 40) -> float:
    """The fraction of pixels within ``tolerance`` of the colour ``bgr``."""
    return float((np.abs(image.astype(int) - bgr).max(axis=2) < tolerance).mean())
