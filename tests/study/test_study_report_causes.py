"""The study's HTML report names each failure's cause (an instrument or an arm parameter) with
its share of the failures and of the samples."""

from __future__ import annotations

import re

from rcmcal.study.contributors import failure_causes
from rcmcal.study.report import failure_causes_section


def _rows(html: str) -> list[list[str]]:
    return [re.findall(r"<td>(.*?)</td>", row) for row in re.findall(r"<tr>(.*?)</tr>", html)]


def test_the_table_names_each_cause_with_its_share():
    labels = ["arm:joint_4.offset"] * 3 + ["arm:joint_5.offset", "instrument:holder_d6.x"]
    summary = {"samples": 20, "failure_causes": failure_causes(labels, 20)}
    html = "".join(failure_causes_section(summary))
    rows = [r for r in _rows(html) if r]
    assert rows[0] == ["instrument", "(all)", "1", "20.0", "5.0"]
    assert rows[1] == ["instrument", "holder_d6.x", "1", "20.0", "5.0"]
    assert rows[2] == ["arm", "(all)", "4", "80.0", "20.0"]
    assert rows[3] == ["arm", "joint_4.offset", "3", "60.0", "15.0"]  # most first
    assert rows[4] == ["arm", "joint_5.offset", "1", "20.0", "5.0"]
    assert "What caused the failures" in html


def test_no_failure_says_so_and_names_are_escaped():
    none = "".join(failure_causes_section({"samples": 5, "failure_causes": failure_causes([], 5)}))
    assert "No failure to attribute" in none and "<table>" not in none
    odd = failure_causes(["arm:<j>"], 1)
    html = "".join(failure_causes_section({"samples": 1, "failure_causes": odd}))
    assert "&lt;j&gt;" in html and "<j>" not in html


def test_the_report_holds_the_table():
    from rcmcal.study.report import render_report
    from tests import study_reference as reference
    from tests.study.test_study_summary import META, PLANES, synthetic_rows

    rows = synthetic_rows(60, seed=3)
    summary = reference.summarise(rows, PLANES, 0.5, 1.0)
    page = render_report(META, summary, rows)
    arm = summary["failure_causes"]["arm"]
    assert arm["samples"] > 0 and "What caused the failures" in page
    assert f"<td>arm</td><td>(all)</td><td>{arm['samples']}</td>" in page
