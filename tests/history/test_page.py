"""The history page: what it states, and how it looks in a real browser (Chromium)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from rcmcal.history.location import resolve_location
from rcmcal.history.page import CALIBRATE, TOLERANCE, VERIFY, render_page, write_page
from rcmcal.history.store import open_store
from tests.history.helpers import rcm_record
from tests.report.test_report import _chromium, _share, screenshot


@pytest.fixture()
def drifting(tmp_path):
    """A calibration and four verifies of eye5dof whose RCM error drifts towards 0.5 mm."""
    location = resolve_location(str(tmp_path / "h.sqlite"))
    with open_store(location) as store:
        for day, value in enumerate([0.0, 0.08, 0.16, 0.24, 0.32]):
            kind = "calibrate" if day == 0 else "verify"
            store.add(
                rcm_record(
                    {"xz": value, "xy": -value / 4},
                    kind,
                    f"2026-02-{day + 1:02d}T08:00:00Z",
                    sigma_mm=0.04,
                )  # fmt: skip
            )
        return store.runs()


def test_the_page_states_the_drift_the_error_bars_and_the_days(drifting):
    from datetime import datetime, timezone

    page = render_page(drifting, "h.sqlite", now=datetime(2026, 2, 11, 8, tzinfo=timezone.utc))
    assert "10.0 days since the last calibration within tolerance" in page
    assert (
        "plane xz: the RCM error trend (last 5 runs) leaves the tolerance of ±0.5 mm within 3 runs"
        in page
    )
    assert "plane xy" not in page.split("Drift.")[-1].split("</p>")[0]
    assert "one bootstrap standard deviation" in page
    assert page.count("data:image/png;base64,") == 2


def test_the_page_renders_in_chromium(drifting, tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip("no Chromium: the browser check needs it")
    page = write_page(tmp_path / "page.html", drifting, "h.sqlite")
    image = screenshot(browser, page, tmp_path)

    def bgr(colour: str) -> tuple[int, int, int]:
        r, g, b = (int(colour[i : i + 2], 16) for i in (1, 3, 5))
        return b, g, r

    # the charts are drawn: the calibrate and verify points, the tolerance lines
    for colour in (CALIBRATE, VERIFY, TOLERANCE):
        assert _share(image, bgr(colour)) > 0.0002, colour
    dark = float((image.min(axis=2) < 100).mean())
    assert 0.005 < dark < 0.5, dark
    if os.environ.get("RCMCAL_HISTORY_SHOT"):  # a copy to look at
        Path(os.environ["RCMCAL_HISTORY_SHOT"]).write_bytes((tmp_path / "page.png").read_bytes())
