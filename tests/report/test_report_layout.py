"""The report's figures as a browser lays them out (issue 35): every label and legend at
least 9 pt on the page, none outside its figure, none over another label, a bar or a legend,
and no bar under a legend. Measured in Debian's headless Chromium by a script in a test copy
of the page that writes every SVG text's, bar's and legend's box and type size into the DOM
(``--dump-dom``), on an eye5dof report whose xy deviation starts at 11 times its tolerance."""

from __future__ import annotations

import html
import json
import re
import subprocess
from types import SimpleNamespace

import pytest

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration.loop import run_calibration
from rcmcal.report.html import render_report
from rcmcal.sim.world import parse_perturbation
from tests.report.test_report import _chromium, _Observed

#: The smallest type allowed on the page (points).
MIN_PT = 9.0
#: Boxes may touch: overlaps up to this many CSS pixels each way are not counted.
SLACK_PX = 1.0
#: Runs in the test copy: each figure's texts, bars and legends, their boxes in CSS px.
MEASURE = """<script>
(() => {
  const box = e => { const r = e.getBoundingClientRect();
                     return [r.left, r.top, r.right, r.bottom]; };
  const figures = [...document.querySelectorAll('svg.figure')].map(svg => ({
    label: svg.getAttribute('aria-label'),
    box: box(svg),
    texts: [...svg.querySelectorAll('text')].filter(t => t.textContent.trim()).map(t => {
      const m = t.getScreenCTM();
      const px = parseFloat(getComputedStyle(t).fontSize) * Math.hypot(m.a, m.b);
      return {text: t.textContent, box: box(t), pt: px * 0.75,
              legend: t.closest('[id$="-legend"]') !== null};
    }),
    bars: [...svg.querySelectorAll('g[id*="-bar-"] path')].map(p => ({
      id: p.closest('g').id, box: box(p)})),
    legends: [...svg.querySelectorAll('g[id$="-legend"]')].map(g => ({id: g.id, box: box(g)})),
  }));
  const out = document.createElement('pre');
  out.id = 'layout';
  out.textContent = JSON.stringify(figures);
  document.body.appendChild(out);
})();
</script>"""


@pytest.fixture(scope="module")
def large_deviation(eye5dof):
    """eye5dof whose xy deviation starts at -11.5 deg (11.5 tolerances), calibrated."""
    from rcmcal.cli.commands.calibrate_output import calibration_document

    protocol = build_protocol(analyse(eye5dof, AnalysisSettings(samples_per_cycle=24)))
    physical = eye5dof.model.with_deltas(parse_perturbation(eye5dof, "d5=2.65,o2=-3,l2=-2.5"))
    result = run_calibration(
        eye5dof, protocol, _Observed(eye5dof, physical), progress=lambda t: None
    )
    document = calibration_document(
        SimpleNamespace(setup=eye5dof, protocol=protocol), result, None, None
    )
    first_xy = next(it for it in document["iterations"] if it["plane"] == "xy")
    assert first_xy["deviation_deg"] < -10 * protocol.tolerance.deviation_deg  # the case
    return render_report(eye5dof, protocol, result, document)


def measured_layout(browser: str, page: str, folder) -> list[dict]:
    """Each figure's layout as Chromium (1280 px wide window) lays out ``page``."""
    copy = folder / "layout.html"
    copy.write_text(page.replace("</body>", MEASURE + "</body>"), encoding="utf-8")
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--hide-scrollbars", f"--user-data-dir={folder / 'profile'}"]  # fmt: skip
    done = subprocess.run(
        [browser, *flags, "--window-size=1280,1400", "--dump-dom", copy.as_uri()],
        capture_output=True,
        text=True,
        timeout=120,
    )
    found = re.search(r"<pre id=\"layout\">(.*?)</pre>", done.stdout, re.S)
    assert found, done.stderr[-2000:]
    return json.loads(html.unescape(found.group(1)))


def _overlap(a, b) -> bool:
    return (
        min(a[2], b[2]) - max(a[0], b[0]) > SLACK_PX
        and min(a[3], b[3]) - max(a[1], b[1]) > SLACK_PX
    )


def _inside(inner, outer) -> bool:
    return (
        inner[0] >= outer[0] - SLACK_PX
        and inner[1] >= outer[1] - SLACK_PX
        and inner[2] <= outer[2] + SLACK_PX
        and inner[3] <= outer[3] + SLACK_PX
    )


def layout_faults(figure: dict) -> list[str]:
    """What is too small, outside the figure, or over something else, in words."""
    faults = []
    texts, bars, legends = figure["texts"], figure["bars"], figure["legends"]
    for t in texts:
        if t["pt"] < MIN_PT:
            faults.append(f"{t['text']!r} is {t['pt']:.1f} pt")
        if not _inside(t["box"], figure["box"]):
            faults.append(f"{t['text']!r} lies outside its figure")
    for i, a in enumerate(texts):
        faults += [
            f"{a['text']!r} overlaps {b['text']!r}"
            for b in texts[i + 1 :]
            if _overlap(a["box"], b["box"])
        ]
        faults += [
            f"{a['text']!r} overlaps bar {b['id']}" for b in bars if _overlap(a["box"], b["box"])
        ]
        if not a["legend"]:
            faults += [
                f"{a['text']!r} lies under legend {g['id']}"
                for g in legends
                if _overlap(a["box"], g["box"])
            ]
    for b in bars:
        faults += [
            f"bar {b['id']} runs under {g['id']}" for g in legends if _overlap(b["box"], g["box"])
        ]
        if not _inside(b["box"], figure["box"]):
            faults.append(f"bar {b['id']} lies outside its figure")
    return faults


def test_no_label_is_small_hidden_or_outside_in_chromium(large_deviation, tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip(
            "no Chromium (/usr/bin/chromium absent, none on PATH): the layout check needs it"
        )
    figures = measured_layout(browser, large_deviation, tmp_path)
    labels = [f["label"] for f in figures]
    assert len(figures) == 2 + 2, labels  # the two before/after charts, one per plane
    assert sum(len(f["bars"]) for f in figures) == 2 * 4  # before and after, 2 planes x 2
    assert sum(len(f["legends"]) for f in figures) == 4
    faults = {f["label"]: layout_faults(f) for f in figures}
    assert not any(faults.values()), faults
    words = [t["text"] for f in figures for t in f["texts"]]
    assert any(w.startswith("before -11.475 deg") for w in words), words  # the hidden one
    assert "before -11.47 deg" in words and "after +0.00 deg" in words  # the change, drawn
    smallest = min(t["pt"] for f in figures for t in f["texts"])
    assert smallest >= MIN_PT


def test_the_layout_check_finds_what_it_looks_for():
    """The check itself: a small label, one outside, one over another and a bar under a legend
    are each reported."""
    figure = {
        "box": [0, 0, 100, 100],
        "texts": [
            {"text": "a", "box": [10, 10, 30, 20], "pt": 8.0, "legend": False},
            {"text": "b", "box": [20, 12, 40, 22], "pt": 10.0, "legend": False},
            {"text": "c", "box": [90, 90, 120, 99], "pt": 10.0, "legend": True},
        ],
        "bars": [{"id": "x-bar-before-0", "box": [0, 50, 80, 60]}],
        "legends": [{"id": "x-legend", "box": [70, 40, 100, 70]}],
    }
    faults = " | ".join(layout_faults(figure))
    for expected in (
        "'a' is 8.0 pt",
        "'c' lies outside",
        "'a' overlaps 'b'",
        "runs under x-legend",
    ):
        assert expected in faults, faults


#: The page's column for figures: max-width 1200 px less 1 em padding each side (CSS px).
COLUMN_PX = 1200 - 2 * 16


def test_every_figures_type_is_9_pt_at_its_size_in_the_column(large_deviation):
    """Without a browser: each inline SVG's own size (pt) and viewBox give the scale at which
    the page's column shows it (never wider than the column), and every font size in it
    (``font-size: Npx`` in viewBox units) is at least 9 pt at that scale."""
    svgs = re.findall(r"<svg class='figure'.*?</svg>", large_deviation, re.S)
    assert len(svgs) == 4
    for svg in svgs:
        width_pt = float(re.search(r'width="([\d.]+)pt"', svg).group(1))
        view_width = float(re.search(r'viewBox="[\d.]+ [\d.]+ ([\d.]+) ', svg).group(1))
        shown_px = min(width_pt * 4 / 3, COLUMN_PX)  # max-width: 100% of the column
        assert shown_px == width_pt * 4 / 3, "a figure wider than the column is scaled down"
        pt_per_unit = shown_px * 0.75 / view_width
        sizes = [float(v) for v in re.findall(r"<text style=\"font-size: ([\d.]+)px", svg)]
        assert len(sizes) == svg.count("<text ") > 10  # every text has its size
        assert min(sizes) * pt_per_unit >= MIN_PT, (min(sizes), pt_per_unit)


def test_the_figures_share_no_id_and_every_reference_resolves(large_deviation):
    """Four inline SVGs on one page: matplotlib numbers each figure's ids from 1, so they are
    prefixed per figure; a clip path or marker referenced is defined once."""
    ids = re.findall(r' id="([^"]+)"', large_deviation)
    assert len(ids) == len(set(ids)) > 100
    refs = set(re.findall(r"url\(#([^)]+)\)", large_deviation))
    refs |= set(re.findall(r'href="#([^"]+)"', large_deviation))
    assert refs and refs <= set(ids)
