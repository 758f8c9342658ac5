"""Fuzzing the calibration edges through the CLI, in one process: generated malformed
protocols, measured files and command-line numbers of ``protocol``, ``calibrate``, ``update``
and ``simulate``.

Every case must give exit code 2, exactly one line on stderr, nothing on stdout, and leave no
file in the output folder. Each test reports its failing cases all at once.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import ProtocolError, build_protocol
from rcmcal.analysis.protocol_io import dump_yaml, parse_protocol, protocol_document

pytestmark = pytest.mark.slow

#: Keys the loader requires (dropping one must be refused); the others have defaults.
REQUIRED = {
    "format_version", "robot", "urdf_checksum", "dof", "tip_frame", "rcm_distance_mm",
    "needle_length_mm", "amplitude_deg", "planes", "parameters", "steps", "tolerance",
    "sensitivity", "identifiability", "name", "normal", "urdf_parameter", "unit", "instrument",
    "effects", "class", "position_mm", "deviation_deg", "plane", "rows", "matrix",
    "identifiable", "joint", "value",
}  # fmt: skip
#: Keys named in REQUIRED that have a default at these places.
OPTIONAL = {
    "thresholds.position_mm",
    "thresholds.deviation_deg",
    "parameters.0.joint",
    "identifiability.parameters",
}
#: Keys whose value is not read (free text), or where any value of the kind is valid.
FREE = {"units", "condition_number", "urdf", "tip_frame_reason"}
POSITIVE = {"rcm_distance_mm", "needle_length_mm", "amplitude_deg", "delta_mm", "delta_deg"}
BAD_ANY = [None, "text", [1], {"a": 1}]
BAD_NUMBER = [None, True, False, "1.0", [1.0], {}, math.nan, math.inf, -math.inf, 1e12]
BAD_INTEGER = [None, True, "1", 1.5, -1, 10**12, math.nan]
BAD_STRING = [None, 1, True, [], {}, "", "x" * 2000]
BAD_BOOL = [None, 1, 0, "true", "yes", 1.0]
BAD_LIST = [None, "x", 1, {}, True]
BAD_MAPPING = [None, "x", 1, [], True]


@pytest.fixture(scope="module")
def document(eye5dof) -> dict:
    protocol = build_protocol(analyse(eye5dof, AnalysisSettings(samples_per_cycle=24)))
    return yaml.safe_load(dump_yaml(protocol))


@pytest.fixture(scope="module")
def document_once(document) -> dict:
    return document


@pytest.fixture(scope="module")
def measured(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("measured") / "xz.json"
    path.write_text(json.dumps({"rcm_to_tip_mm": 21.0, "deviation_deg": 0.5}))
    return path


def bad_values(key: str, value: Any) -> list[Any]:
    if isinstance(value, bool):
        return BAD_BOOL
    if isinstance(value, int):
        return BAD_INTEGER
    if isinstance(value, float):
        return BAD_NUMBER + ([0.0, -1.0] if key in POSITIVE else [])
    if isinstance(value, str):
        return BAD_STRING
    if isinstance(value, list):
        return BAD_LIST
    if isinstance(value, dict):
        return BAD_MAPPING
    return BAD_ANY


def paths(node: Any, prefix: tuple = ()) -> Iterator[tuple[tuple, str, Any]]:
    """(path, last key, value) of every field; lists: their first entry only."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield prefix + (key,), str(key), value
            yield from paths(value, prefix + (key,))
    elif isinstance(node, list) and node:
        yield prefix + (0,), "", node[0]
        yield from paths(node[0], prefix + (0,))


def mutated(document: dict, path: tuple, value: Any, drop: bool = False) -> dict:
    doc = copy.deepcopy(document)
    node = doc
    for key in path[:-1]:
        node = node[key]
    if drop:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return doc


def dump(document: Any) -> str:
    return yaml.dump(document, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper))


def protocol_cases(document: dict) -> Iterator[tuple[str, str]]:
    """(label, file text) of malformed protocols."""
    for path, key, value in paths(document):
        parent_key = str(path[-2]) if len(path) > 1 else ""
        if key in FREE or parent_key in {"observed_by"} or "units" in path:
            continue
        if isinstance(path[-1], int) and parent_key in {"warnings", "singular_values"}:
            if parent_key == "singular_values":
                continue
        for bad in bad_values(key, value):
            text = dump(mutated(document, path, bad))
            yield f"{'.'.join(map(str, path))} = {bad!r:.30}", text
        dotted = ".".join(map(str, path))
        if key in REQUIRED and not isinstance(path[-1], int) and dotted not in OPTIONAL:
            yield f"drop {dotted}", dump(mutated(document, path, None, True))
    yield from [
        ("top level is a list", "[1, 2]"),
        ("top level is a string", "protocol"),
        ("empty file", ""),
        ("not YAML", "steps: [unclosed"),
        ("binary", "\x00\x01\xff\xfe" * 50),
        ("python tag", "!!python/object/apply:os.system ['echo owned']"),
        ("alias bomb", "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
            f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
            for p, c in zip("abcdefgh", "bcdefghi")
        )),
        ("deep nesting", "[" * 5000 + "]" * 5000),
    ]  # fmt: skip


def run(cli, *argv):
    """The CLI's result, or the exception that escaped it (a traceback a user would see)."""
    try:
        return cli(*argv)
    except Exception as exc:  # noqa: BLE001 - a crash is a failing case, reported with the rest
        return exc


def check(res, out_dir: Path) -> str:
    """'' when the case behaved (exit 2, one stderr line, no stdout, no file), else why."""
    if isinstance(res, Exception):
        for left in out_dir.iterdir():
            left.unlink()
        return f"traceback: {type(res).__name__}: {str(res)[:80]}"
    problems = []
    if res.code != 2:
        problems.append(f"exit {res.code}")
    if len(res.err_lines) != 1:
        problems.append(f"{len(res.err_lines)} stderr lines: {res.err[-300:]!r}")
    if res.out:
        problems.append("stdout not empty")
    left = sorted(p.name for p in out_dir.iterdir()) if out_dir.exists() else []
    if left:
        problems.append(f"left {left}")
    for path in out_dir.iterdir():  # a clean folder for the next case
        path.unlink()
    return "; ".join(problems)


def test_malformed_protocols(cli, tmp_path, document, measured):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    bad = tmp_path / "bad.yaml"
    failures, count = [], 0
    for label, text in protocol_cases(document):
        count += 1
        bad.write_text(text, encoding="utf-8", errors="surrogateescape")
        res = run(cli, "update", "--protocol", bad, "--measured", f"xz={measured}",
                  "-o", out_dir / "next.urdf")  # fmt: skip
        problem = check(res, out_dir)
        if problem:
            failures.append(f"{label}: {problem}")
    assert count > 500
    assert failures == [], f"{len(failures)} of {count} cases:\n" + "\n".join(failures[:40])


def measured_cases() -> Iterator[tuple[str, str]]:
    good = {"rcm_to_tip_mm": 21.0, "deviation_deg": 0.5}
    yield from [
        ("not JSON", "{rcm"),
        ("empty", ""),
        ("binary", "\x00\xff" * 10),
        ("a list", "[1, 2]"),
        ("a string", '"xz"'),
        ("a number", "3"),
        ("deep nesting", "[" * 100000 + "]" * 100000),
    ]
    for key in good:
        for bad in ["null", "true", "false", '"1"', "[]", "{}", "NaN", "Infinity", "-Infinity",
                    "1e400"]:  # fmt: skip
            yield f"{key} = {bad}", json.dumps(good).replace(json.dumps(good[key]), bad, 1)
        yield f"missing {key}", json.dumps({k: v for k, v in good.items() if k != key})


def test_malformed_measured_files(cli, tmp_path, document):
    protocol = tmp_path / "p.yaml"
    protocol.write_text(yaml.safe_dump(document))
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    m = tmp_path / "m.json"
    failures, count = [], 0
    cases = [(label, text, f"xz={m}") for label, text in measured_cases()]
    cases += [
        ("unknown plane", json.dumps({"yz": {"rcm_to_tip_mm": 1, "deviation_deg": 0}}), str(m)),
        ("result not a mapping", json.dumps({"xz": [1, 2]}), str(m)),
        ("file missing", None, f"xz={tmp_path / 'nope.json'}"),
        ("a directory", None, f"xz={tmp_path}"),
        ("empty path", None, "xz="),
    ]
    for method in ("gauss-newton", "rules"):
        for label, text, item in cases:
            count += 1
            if text is not None:
                m.write_text(text, encoding="utf-8", errors="surrogateescape")
            res = run(cli, "update", "--protocol", protocol, "--measured", item, "--method", method,
                      "-o", out_dir / "next.urdf")  # fmt: skip
            problem = check(res, out_dir)
            if problem:
                failures.append(f"{method} {label}: {problem}")
    m.write_text(json.dumps({"rcm_to_tip_mm": 21.0, "deviation_deg": 0.5}))
    res = run(cli, "update", "--protocol", protocol, "--measured", f"xz={m}", "--measured", f"xz={m}",
              "-o", out_dir / "next.urdf")  # fmt: skip
    count += 1
    if check(res, out_dir):
        failures.append(f"plane measured twice: {check(res, out_dir)}")
    assert failures == [], f"{len(failures)} of {count} cases:\n" + "\n".join(failures)


BAD_FLOATS = ["nan", "inf", "-inf", "0", "-1", "x", "", "1e999", "True"]
BAD_COUNTS = ["0", "-1", "1.5", "x", "", "nan", str(10**12)]


def number_cases(protocol: Path, measured: Path) -> Iterator[tuple[str, list[str]]]:
    proto = ["protocol", "eye5dof"]
    for flag in ("--amplitude-deg", "--delta-mm", "--delta-deg", "--threshold-mm",
                 "--threshold-deg", "--tolerance-mm", "--tolerance-deg"):  # fmt: skip
        for bad in BAD_FLOATS:
            yield f"protocol {flag} {bad}", [*proto, flag, bad, "-o", "OUT/p.yaml"]
    for bad in BAD_COUNTS + ["21"]:
        yield f"protocol --repetitions {bad}", [*proto, "--repetitions", bad, "-o", "OUT/p.yaml"]
    cal = ["calibrate", "eye5dof", "--protocol", str(protocol)]
    for flag in ("--pixel-size-mm", "--tolerance-mm", "--tolerance-deg", "--max-step-mm",
                 "--max-step-deg"):  # fmt: skip
        for bad in BAD_FLOATS:
            yield f"calibrate {flag} {bad}", [*cal, flag, bad, "-o", "OUT/c.urdf"]
    for flag in ("--assembly-seed", "--noise-seed", "--width", "--height", "--max-iterations"):
        counts = [b for b in BAD_COUNTS if not (flag.endswith("-seed") and b == "0")]
        for bad in counts + ["-5", "63" if flag in ("--width", "--height") else "-2"]:
            yield f"calibrate {flag} {bad}", [*cal, flag, bad, "-o", "OUT/c.urdf"]
    for bad in ["d5=nan", "d5=inf", "d5=-inf", "d5=1e9", "d5=", "d5", "=1", "d9=1", "d5=1,o2=x"]:
        yield f"calibrate --perturb {bad}", [*cal, "--perturb", bad, "-o", "OUT/c.urdf"]
    up = ["update", "--protocol", str(protocol), "--measured", f"xz={measured}"]
    for flag in ("--max-step-mm", "--max-step-deg"):
        for bad in BAD_FLOATS:
            yield f"update {flag} {bad}", [*up, flag, bad, "-o", "OUT/n.urdf"]
    yield "update --method bogus", [*up, "--method", "bogus", "-o", "OUT/n.urdf"]
    sim = ["simulate", "eye5dof", "--plane", "xz"]
    for flag in ("--pixel-size-mm", "--amplitude-deg"):
        for bad in BAD_FLOATS:
            yield f"simulate {flag} {bad}", [*sim, flag, bad, "-o", "OUT/frames"]
    for flag in ("--noise-seed", "--assembly-seed", "--frames", "--width", "--height"):
        for bad in [b for b in BAD_COUNTS if not (flag.endswith("-seed") and b == "0")]:
            yield f"simulate {flag} {bad}", [*sim, flag, bad, "-o", "OUT/frames"]
    for bad in ["d5=nan", "d5=inf", "d5=1e9", "d5", "d9=1"]:
        yield f"simulate --perturb {bad}", [*sim, "--perturb", bad, "-o", "OUT/frames"]
    # outputs: onto a directory, onto an input, two outputs the same
    yield "protocol -o DIR", [*proto, "-o", "OUT"]
    yield "calibrate -o X --report X", [*cal, "-o", "OUT/x", "--report", "OUT/x"]
    yield "calibrate -o PROTOCOL", [*cal, "-o", str(protocol)]
    yield "update -o PROTOCOL", [*up, "-o", str(protocol)]
    yield "update -o MEASURED", [*up, "-o", str(measured)]


def test_bad_command_line_numbers_and_outputs(cli, tmp_path, document, measured):
    protocol = tmp_path / "p.yaml"
    protocol.write_text(yaml.safe_dump(document))
    before = protocol.read_text(), measured.read_text()
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    failures, count = [], 0
    for label, argv in number_cases(protocol, measured):
        count += 1
        res = run(cli, *[a.replace("OUT", str(out_dir)) for a in argv])
        problem = check(res, out_dir)
        if problem:
            failures.append(f"{label}: {problem}")
    assert (protocol.read_text(), measured.read_text()) == before
    assert count > 200
    assert failures == [], f"{len(failures)} of {count} cases:\n" + "\n".join(failures)


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**15), 10**15)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=10,
)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_documents_are_refused_or_round_trip(document_once, data):
    """Any value at any field: the loader refuses it with a ProtocolError, or what it accepts
    is a protocol that writes back to a document it reads again unchanged."""
    fields = list(paths(document_once))
    path, _, _ = data.draw(st.sampled_from(fields))
    value = data.draw(json_values)
    doc = mutated(document_once, path, value, drop=data.draw(st.booleans()))
    try:
        protocol = parse_protocol(doc, "fuzz.yaml")
    except ProtocolError as exc:
        assert str(exc).startswith("protocol fuzz.yaml: ") and "\n" not in str(exc)
        return
    assert parse_protocol(protocol_document(protocol)) == protocol
