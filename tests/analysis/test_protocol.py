"""``rcmcal protocol``: the document, the YAML file, validation, the CLI, public URDFs."""

from __future__ import annotations

import json

import pytest
import yaml

from rcmcal.analysis.protocol import ProtocolError, check_robot
from rcmcal.analysis.protocol_io import load_protocol, parse_protocol, protocol_document
from rcmcal.cli.main import main
from tests.public_urdfs import public_urdf


@pytest.fixture()
def run_cli(cli):
    def run(*argv):
        res = cli(*argv)
        return res.code, res.out, res.err

    return run


@pytest.fixture(scope="module")
def eye_protocol_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("protocol") / "eye5dof.yaml"
    assert main(["protocol", "eye5dof", "-o", str(path), "--json"]) == 0
    return path


def test_protocol_json_keys_and_steps(run_cli):
    code, out, _ = run_cli("protocol", "eye5dof", "--json")
    assert code == 0
    doc = json.loads(out)
    for key in (
        "robot",
        "dof",
        "tip_frame",
        "rcm_distance_mm",
        "needle_length_mm",
        "amplitude_deg",
        "delta_mm",
        "planes",
        "parameters",
        "coupled",
        "steps",
        "tolerance",
        "warnings",
    ):
        assert key in doc, key
    assert [p["name"] for p in doc["planes"]] == ["xz", "xy"]
    steps = {s["plane"]: s for s in doc["steps"]}
    assert steps["xz"]["position"] == ["d5"] and steps["xz"]["deviation"] == ["o2"]
    assert steps["xy"]["position"] == ["d5"] and steps["xy"]["deviation"] == ["l2"]
    assert steps["xz"]["gains"]["position"]["d5"] == pytest.approx(1.0, abs=1e-6)
    assert doc["tolerance"] == {"position_mm": 0.5, "deviation_deg": 1.0}
    by_name = {p["name"]: p for p in doc["parameters"]}
    assert by_name["o2"]["instrument"] and by_name["o2"]["unit"] == "mm"
    assert by_name["o2"]["nominal"] == pytest.approx(17.7)
    assert by_name["o2"]["effects"]["xz"]["class"] == "dev"
    assert any("o2" in g and "l1" in g for g in doc["coupled"])


def test_human_output_has_the_paper_table(run_cli):
    code, out, _ = run_cli("protocol", "vs060")
    assert code == 0
    assert "Named parameters (paper layout)" in out
    assert "plane xz: position -> adjust d6" in out and "deviation -> adjust d4" in out
    assert "plane yz: position -> adjust d6" in out and "deviation -> adjust d7" in out


def test_yaml_file_round_trips_and_validates(eye_protocol_file, eye5dof):
    doc = load_protocol(eye_protocol_file)
    assert doc.format_version == 1
    assert len(doc.sensitivity.matrix) == 4
    assert protocol_document(doc) == yaml.safe_load(
        eye_protocol_file.read_text()
    )  # same file format
    assert parse_protocol(protocol_document(doc)) == doc
    check_robot(doc, eye5dof.model.checksum)
    with pytest.raises(ProtocolError, match="different robot"):
        check_robot(doc, "0" * 64)


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.pop("steps"), "steps: missing"),
        (lambda d: d.update(format_version=99), "format_version: 99 is not supported"),
        (
            lambda d: d["steps"][0]["position"].append("d9"),
            r"steps\[0\].position\[1\]: unknown parameter 'd9'",
        ),
        (lambda d: d["planes"].pop(), "exactly two planes"),
        (lambda d: d["tolerance"].update(position_mm=-1), "tolerance.position_mm"),
        (lambda d: d["sensitivity"]["matrix"].pop(), "sensitivity.matrix"),
        (
            lambda d: d["parameters"][0].update(effects=[]),
            r"parameters\[0\].effects: expected a mapping",
        ),
        (lambda d: d.update(home="0,0,0"), "home: expected a list, got '0,0,0'"),
        (lambda d: d.pop("identifiability"), "identifiability: missing"),
        (lambda d: d["parameters"][3].pop("instrument"), r"parameters\[3\].instrument: missing"),
        (lambda d: d.update(repetitions=10**9), "repetitions: expected an integer within"),
        (lambda d: d.update(samples_per_cycle=10**7), "samples_per_cycle: expected an integer"),
        (lambda d: d.update(rcm_distance_mm=True), "rcm_distance_mm: expected a number, got True"),
        (lambda d: d["tolerance"].update(deviation_deg=float("nan")), "expected a finite number"),
        (
            lambda d: d["identifiability"]["identifiable"].append("o1"),
            "'o1' is not an instrument parameter",
        ),
    ],
)
def test_invalid_protocol_files_are_refused_precisely(tmp_path, eye_protocol_file, mutate, message):
    doc = yaml.safe_load(eye_protocol_file.read_text())
    mutate(doc)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(ProtocolError, match=message):
        load_protocol(bad)


def test_not_yaml_is_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps: [unclosed")
    with pytest.raises(ProtocolError, match="not valid YAML"):
        load_protocol(bad)


@pytest.mark.slow
def test_plot_writes_figures(tmp_path, run_cli):
    code, _, err = run_cli("protocol", "eye5dof", "--plot", str(tmp_path), "--json")
    assert code == 0
    names = {p.name for p in tmp_path.glob("*.png")}
    assert {"o2.png", "l1.png", "d5.png", "l2.png"} <= names


@pytest.mark.parametrize(
    "argv, message",
    [
        (["protocol", "eye5dof", "--tip-frame", "nope"], "frame 'nope' does not exist"),
        (["protocol", "eye5dof", "--amplitude-deg", "40"], "joint limits"),
        (
            ["protocol", "eye5dof", "--delta-mm", "0"],
            "argument --delta-mm: '0' must be greater than 0",
        ),
        (["protocol", "eye5dof", "--instrument", "d9"], "unknown parameter 'd9'"),
    ],
)
def test_protocol_bad_input(run_cli, argv, message):
    code, out, err = run_cli(*argv)
    assert code == 2 and message in err and out == ""
    assert len(err.strip().splitlines()) == 1


def test_failed_protocol_writes_nothing(tmp_path, run_cli):
    target = tmp_path / "p.yaml"
    code, _, _ = run_cli("protocol", "eye5dof", "--amplitude-deg", "40", "-o", str(target))
    assert code == 2 and not target.exists() and list(tmp_path.iterdir()) == []


def test_shipped_urdf_path(run_cli):
    code, out, _ = run_cli("protocol", "robots/urdf/vs060.urdf", "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["dof"] == 6 and len(doc["planes"]) == 2
    assert doc["tip_frame"] == "needle_tip"
    # the bare URDF's instrument parameters default to the tool (fixed joints after joint 6):
    # the three translations of the joint that places the tip, an identifiable set
    instrument = {p["name"] for p in doc["parameters"] if p["instrument"]}
    assert instrument == {f"needle.{c}" for c in "xyz"}
    assert set(doc["identifiability"]["identifiable"]) == instrument


@pytest.mark.parametrize(
    "relative, tip",
    [
        ("ur_description/urdf/ur5_robot.urdf", "tool0"),
        ("xarm_description/urdf/xarm7.urdf", None),
        ("panda_description/urdf/panda.urdf", "panda_hand"),
        ("kinova_description/robots/kinova.urdf", None),
    ],
)
def test_public_urdfs_get_a_protocol(run_cli, relative, tip):
    path = public_urdf(relative)
    argv = ["protocol", str(path), "--json"] + (["--tip-frame", tip] if tip else [])
    code, out, err = run_cli(*argv)
    assert code == 0, err
    doc = json.loads(out)
    assert len(doc["planes"]) == 2 and doc["dof"] >= 5
    instrument = [p for p in doc["parameters"] if p["instrument"]]
    assert instrument, "a bare URDF gets default instrument parameters"
    assert doc["identifiability"]["rank"] >= 1


def test_public_urdf_with_too_few_joints_is_refused(run_cli, tmp_path):
    path = public_urdf("ur_description/urdf/ur5_robot.urdf")
    text = path.read_text()
    for joint in ("wrist_1_joint", "wrist_2_joint"):
        text = text.replace(f'name="{joint}" type="revolute"', f'name="{joint}" type="fixed"')
    short = tmp_path / "ur5_4dof.urdf"
    short.write_text(text)
    code, _, err = run_cli("protocol", str(short))
    assert code == 2 and "at least 5" in err
