"""Malformed URDFs through the CLI, in this process: one stderr line, exit 2, no file written.

Each case is generated from a valid 5-joint arm by one corruption, grouped in categories
(structure, numbers, XML syntax, encodings, entities, size). Every case runs under a hang
guard (SIGALRM): a case that hangs fails instead of blocking the suite. Valid files with
unknown namespaced attributes and elements must load.
"""

from __future__ import annotations

import os
import random
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import pytest

#: A case that takes longer than this fails (seconds): a hang guard, not a timing test.
HANG_GUARD_S = 30

JOINT = (
    '<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    '<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
    '<limit lower="{lower}" upper="{upper}" effort="10" velocity="{velocity}"/>{extra}</joint>'
)
AXES = ("0 0 1", "0 1 0", "0 1 0", "0 0 1", "0 1 0")


def arm(**fields: str) -> str:
    """A valid 5-joint arm with a fixed tool; ``fields`` replace the first joint's values."""
    links = "".join(
        f'<link name="l{i}"><inertial><origin xyz="0 0 0"/><mass value="1"/>'
        f'<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
        for i in range(6)
    )
    joints = []
    for i in range(5):
        values = dict(
            name=f"j{i}",
            kind="revolute",
            parent=f"l{i}",
            child=f"l{i + 1}",
            xyz="0 0 0.1",
            rpy="0 0 0",
            axis=AXES[i],
            lower="-2",
            upper="2",
            velocity="1",
            extra="",
        )
        if i == 0:
            values.update(fields)
        joints.append(JOINT.format(**values))
    tool = (
        '<link name="tool"/><joint name="tool_joint" type="fixed"><parent link="l5"/>'
        '<child link="tool"/><origin xyz="0 0 0.05"/></joint>'
    )
    return f'<?xml version="1.0"?>\n<robot name="fuzz">{links}{"".join(joints)}{tool}</robot>\n'


def _replace(old: str, new: str, count: int = 1) -> Callable[[], str]:
    return lambda: arm().replace(old, new, count)


def _insert(extra: str) -> Callable[[], str]:
    return lambda: arm().replace("</robot>", extra + "</robot>")


STRUCTURE = {
    "two parents": _insert(
        '<joint name="j9" type="fixed"><parent link="l0"/><child link="l3"/></joint>'
    ),
    "disconnected cycle": _insert(
        '<link name="a"/><link name="b"/>'
        '<joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>'
        '<joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>'
    ),
    "cycle through the root": _insert(
        '<joint name="back" type="fixed"><parent link="tool"/><child link="l0"/></joint>'
    ),
    "two roots": _insert('<link name="orphan"/>'),
    "undefined child link": lambda: arm(child="nowhere"),
    "undefined parent link": lambda: arm(parent="nowhere"),
    "joint to itself": lambda: arm(child="l0"),
    "duplicate link": _insert('<link name="l2"/>'),
    "duplicate joint": lambda: arm().replace('name="j1"', 'name="j0"'),
    "joint without name": lambda: arm(name=""),
    "link without name": _insert("<link/>"),
    "no links": lambda: '<robot name="empty"></robot>',
    "no movable joints": lambda: arm().replace('type="revolute"', 'type="fixed"'),
    "missing child element": _replace('<child link="l1"/>', ""),
    "missing parent element": _replace('<parent link="l0"/>', ""),
    "unknown joint type": lambda: arm(kind="spherical"),
    "floating joint": lambda: arm(kind="floating"),
    "revolute without limit": lambda: arm().replace(
        '<limit lower="-2" upper="2" effort="10" velocity="1"/>', "", 1
    ),
    "lower above upper": lambda: arm(lower="2", upper="-2"),
    "negative velocity": lambda: arm(velocity="-1"),
    "zero axis": lambda: arm(axis="0 0 0"),
    "mimic of an unknown joint": lambda: arm(extra='<mimic joint="ghost"/>'),
    "mimic of a mimic": lambda: (
        arm()
        .replace("</joint>", '<mimic joint="j2"/></joint>', 2)
        .replace('<mimic joint="j2"/></joint>', '<mimic joint="j1"/></joint>', 1)
    ),
    "root element not robot": lambda: (
        arm().replace("<robot ", "<robo ").replace("</robot>", "</robo>")
    ),
}

NUMBERS = {
    f"{where} {value}": (lambda w=where, v=value: arm(**{w: v}))
    for where, template in (
        ("xyz", "0 0 {}"),
        ("rpy", "{} 0 0"),
        ("axis", "0 {} 1"),
        ("lower", "{}"),
        ("upper", "{}"),
        ("velocity", "{}"),
    )
    for value in (template.format(bad) for bad in ("inf", "nan", "-inf", "1e999", "abc"))
}
NUMBERS |= {
    "origin with two numbers": lambda: arm(xyz="0 0"),
    "origin with four numbers": lambda: arm(xyz="0 0 0 0"),
    "mimic multiplier nan": lambda: arm(extra='<mimic joint="j1" multiplier="nan"/>'),
    "mass inf": _replace('<mass value="1"/>', '<mass value="inf"/>'),
    "inertia nan": _replace('ixx="0.1"', 'ixx="nan"'),
    "inertial origin inf": _replace('<origin xyz="0 0 0"/>', '<origin xyz="inf 0 0"/>'),
    "tool origin inf": _replace('<origin xyz="0 0 0.05"/>', '<origin xyz="0 0 inf"/>'),
    "dynamics damping nan": lambda: arm(extra='<dynamics damping="nan" friction="0"/>'),
    "effort inf": _replace('effort="10"', 'effort="inf"'),
}

SYNTAX = {
    "empty": lambda: "",
    "whitespace": lambda: " \n\t\n",
    "truncated": lambda: arm()[: len(arm()) // 2],
    "unclosed root": lambda: "<robot",
    "mismatched tag": _replace("</joint>", "</link>"),
    "garbage after the root": lambda: arm() + "<robot/>",
    "json": lambda: '{"robot": {"name": "x"}}',
    "html": lambda: "<html><body>not a robot</body></html>",
    "unescaped ampersand": lambda: arm().replace('name="fuzz"', 'name="a & b"'),
}

ENCODINGS = {
    "latin-1 bytes undeclared": lambda: arm().replace("fuzz", "f\xfczz").encode("latin-1"),
    "unknown declared encoding": lambda: arm().replace(
        '<?xml version="1.0"?>', '<?xml version="1.0" encoding="klingon"?>'
    ),
    "null byte": lambda: arm().replace("<link", "<li\x00nk", 1),
    "utf-32": lambda: arm().encode("utf-32"),
    "binary": lambda: random.Random(1).randbytes(4096),
    "bom then binary": lambda: b"\xef\xbb\xbf" + random.Random(2).randbytes(512),
}

ENTITIES = {
    "billion laughs": lambda: (
        '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa">'
        + "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(8))
        + ']><robot name="&i;"/>'
    ),
    "external entity": lambda: (
        '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        '<robot name="&x;"/>'
    ),
    "parameter entity": lambda: (
        '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY % p SYSTEM "http://example.com/x">%p;]>'
        "<robot/>"
    ),
    "doctype only": lambda: '<!DOCTYPE robot SYSTEM "robot.dtd">' + arm().split("?>", 1)[1],
    "undefined entity": lambda: arm().replace('name="fuzz"', 'name="&nope;"'),
}

SIZE = {
    "larger than the limit": lambda: b"<robot>" + b" " * (65 * 1024 * 1024) + b"</robot>",
    "200000 nested elements": lambda: "<robot>" + "<a>" * 200_000 + "</a>" * 200_000 + "</robot>",
    "100000-link cycle": lambda: arm().replace(
        "</robot>",
        "".join(f'<link name="c{i}"/>' for i in range(100_000))
        + "".join(
            f'<joint name="cj{i}" type="fixed"><parent link="c{i}"/>'
            f'<child link="c{(i + 1) % 100_000}"/></joint>'
            for i in range(100_000)
        )
        + "</robot>",
    ),
    "a 1 MB attribute": lambda: arm(xyz="0 0 " + "1" * 1_000_000),
}

CATEGORIES = {
    "structure": STRUCTURE,
    "numbers": NUMBERS,
    "syntax": SYNTAX,
    "encodings": ENCODINGS,
    "entities": ENTITIES,
    "size": SIZE,
}
CASES = [
    pytest.param(make, id=f"{category}: {name}")
    for category, cases in CATEGORIES.items()
    for name, make in cases.items()
]
COMMANDS = {
    "protocol": lambda urdf, out: ("protocol", urdf, "-o", out),
    "trajectory": lambda urdf, out: ("trajectory", urdf, "--plane", "xz", "-o", out),
}


@contextmanager
def hang_guard(seconds: int = HANG_GUARD_S) -> Iterator[None]:
    def fail(*_args: object) -> None:
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _write(path, content: str | bytes) -> None:  # noqa: ANN001
    if isinstance(content, str):
        content = content.encode("utf-8", "surrogatepass")
    path.write_bytes(content)


def test_the_base_arm_is_valid(tmp_path, cli):
    path = tmp_path / "arm.urdf"
    _write(path, arm())
    result = cli("trajectory", path, "--plane", "xz", "-o", tmp_path / "out.csv")
    assert result.code == 0, result.err
    assert (tmp_path / "out.csv").is_file()


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("make", CASES)
def test_malformed_urdf_is_one_line_exit_2_and_no_file(make, command, tmp_path, cli):
    path = tmp_path / "bad.urdf"
    _write(path, make())
    out = tmp_path / "out"
    with hang_guard():
        result = cli(*COMMANDS[command](path, out))
    assert result.code == 2, result.err
    assert len(result.err_lines) == 1, result.err
    assert result.err_lines[0].startswith("rcmcal: error: "), result.err
    assert "Traceback" not in result.err and result.out == ""
    assert sorted(os.listdir(tmp_path)) == ["bad.urdf"]


def test_case_count():
    """The report's figures: cases per category (each runs through both commands)."""
    counts = {category: len(cases) for category, cases in CATEGORIES.items()}
    assert sum(counts.values()) == len(CASES) >= 60


@pytest.mark.parametrize(
    "edit",
    [
        pytest.param(lambda t: t.replace('name="fuzz"', 'name="fuzz" drake:x="1"'), id="attr"),
        pytest.param(
            lambda t: t.replace("</robot>", '<drake:collision_filter_group name="g"/></robot>'),
            id="element",
        ),
        pytest.param(
            lambda t: t.replace(
                'name="fuzz"', 'name="fuzz" xmlns:drake="http://drake.mit.edu"'
            ).replace('<joint name="j0"', '<joint drake:accel="1" name="j0"'),
            id="declared",
        ),
        pytest.param(lambda t: t.replace("<link", "<!-- a comment --><link", 1), id="comment"),
        pytest.param(lambda t: t.encode("utf-16"), id="utf-16 with a byte order mark"),
        pytest.param(lambda t: t.encode("utf-16-le"), id="utf-16 detected from '<'"),
    ],
)
def test_valid_variants_load(edit, tmp_path, cli):
    """Unknown namespaced attributes and elements are ignored, declared or not."""
    path = tmp_path / "arm.urdf"
    _write(path, edit(arm()))
    result = cli("trajectory", path, "--plane", "xz", "-o", tmp_path / "out.csv")
    assert result.code == 0, result.err


@pytest.mark.parametrize("case", ["disconnected cycle", "two parents", "cycle through the root"])
def test_a_robot_spec_pointing_to_a_malformed_urdf_is_one_line(case, tmp_path, cli):
    (tmp_path / "bad.urdf").write_text(STRUCTURE[case]())
    spec = tmp_path / "robot.yaml"
    spec.write_text("name: bad\nurdf: bad.urdf\ntip_frame: tool\n")
    with hang_guard():
        result = cli("protocol", spec, "-o", tmp_path / "out.yaml")
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert not (tmp_path / "out.yaml").exists()
