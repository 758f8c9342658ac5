"""The default study includes the arm's accuracy class, and names a failure's cause (issue 32)."""

from __future__ import annotations

import dataclasses
import json

import pytest

pytest.importorskip("distributed")

from rcmcal.robot.spec import ArmAccuracy, dump_robot_spec  # noqa: E402
from rcmcal.study.contributors import failure_causes  # noqa: E402
from rcmcal.study.fast_model import load_fast_model  # noqa: E402
from rcmcal.study.runner import StudyConfig, build_protocol, run_sample  # noqa: E402
from rcmcal.study.summary import summarise  # noqa: E402
from rcmcal.study.tolerances import default_tolerances, to_document  # noqa: E402

LOOSE = ArmAccuracy(joint_offset_deg=1.0, link_length_mm=0.1)


@pytest.fixture(scope="module")
def loose_spec(vs060, tmp_path_factory):
    """vs060 declared with 1 deg joint offsets: the arm alone leaves errors the needle's
    parameters cannot absorb."""
    path = tmp_path_factory.mktemp("loose") / "vs060-loose.yaml"
    dump_robot_spec(dataclasses.replace(vs060.spec, name="vs060-loose", arm_accuracy=LOOSE), path)
    return path


def test_the_default_tolerances_draw_the_arms_class(vs060):
    by_name = {t.parameter: t for t in default_tolerances(vs060)}
    for joint in range(1, 7):
        offset = by_name[f"joint_{joint}.offset"]
        assert (offset.distribution, offset.size, offset.unit) == ("uniform", 0.05, "deg")
    assert by_name["holder_d6.x"].size == 2.0  # d6: the instrument, as before
    assert by_name["joint_3.z"].distribution == "normal"  # d2: the paper's machining sigma
    assert not any(p.startswith(("holder_", "needle")) and by_name[p].size != 2.0 for p in by_name)


def test_a_failed_sample_names_its_cause(loose_spec):
    protocol, setup = build_protocol(str(loose_spec), None, 0.5, 1.0, {})
    tolerances = default_tolerances(setup)
    assert {t.size for t in tolerances if t.parameter.endswith(".offset")} == {1.0}
    config = StudyConfig(
        str(loose_spec), setup.spec.urdf, protocol, to_document(tolerances), "fast",
        load_fast_model().to_document(),
    )  # fmt: skip
    rows = [run_sample(config, seed) for seed in (1, 2, 3)]
    # seeds 1 and 2 fail (measured): the loop cannot explain what joint 4's and 5's offsets did
    assert [r["success"] for r in rows] == [0, 0, 1]
    assert [r["cause_parameter"] for r in rows] == ["arm:joint_4.offset", "arm:joint_5.offset", ""]
    summary = summarise(rows, ["xz", "yz"], 0.5, 1.0)
    assert summary["failure_share"] == pytest.approx(2 / 3)
    arm = summary["failure_causes"]["arm"]
    assert arm["samples"] == 2 and arm["share"] == pytest.approx(2 / 3)
    assert arm["parameters"] == {"joint_4.offset": 1, "joint_5.offset": 1}
    assert summary["failure_causes"]["instrument"]["samples"] == 0


def test_failure_causes_count_by_source_and_parameter():
    causes = failure_causes(["arm:joint_5.offset", "instrument:d6", "arm:joint_5.offset", ""], 8)
    assert causes["arm"] == {"samples": 2, "share": 0.25, "parameters": {"joint_5.offset": 2}}
    assert causes["instrument"]["parameters"] == {"d6": 1}


@pytest.mark.slow
def test_the_study_text_and_json_report_the_failure_share(loose_spec, cli, tmp_path):
    r = cli("study", loose_spec, "--samples", "3", "--seed", "1", "-o", tmp_path / "s")
    assert r.code == 0, r.err
    assert "failure share 66.7 %, caused by: arm 2 (66.7 %, most joint_" in r.out
    doc = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert doc["failure_causes"]["arm"]["samples"] == 2
