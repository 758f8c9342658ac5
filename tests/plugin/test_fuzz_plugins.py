"""Fuzz the plugin edges: hostile plugins, robot specs (from plugins and YAML), names and
checkpoints, each run through the CLI in this process (the ``cli`` fixture).

Every bad input must give exactly one line on stderr, exit code 2, and leave no file; a
broken plugin must never stop ``rcmcal robots`` (exit 0, strict JSON, one warning line). The
cases are generated from small tables of hostile values; ``CASES`` counts them by category.
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import pytest
import yaml

from rcmcal.plugin.manager import default_registry
from tests.hostile_inputs import ARM_URDF, hostile_names
from tests.plugin_fixtures import activate, make_distribution

#: hostile values for any field: wrong types, non-finite and huge numbers, hostile strings
HOSTILE_VALUES = {
    "none": None,
    "true": True,
    "zero": 0,
    "negative": -1,
    "nan": math.nan,
    "inf": math.inf,
    "huge": 1e308,
    "empty-str": "",
    "newline-str": "a\nb",
    "300-chars": "x" * 300,
    "list": [1, 2],
    "dict": {"a": 1},
}


def _snapshot(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def assert_one_line_exit_2(done, folder: Path, before: set[str]) -> None:  # noqa: ANN001
    assert done.code == 2, (done.code, done.err)
    assert len(done.err_lines) == 1, done.err
    assert done.err_lines[0].startswith("rcmcal: error: ") and "Traceback" not in done.err
    assert _snapshot(folder) == before, "a file was written"


@pytest.fixture()
def plugin(tmp_path, monkeypatch):
    """Install a throw-away plugin distribution for in-process CLI calls."""
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)
    count = [0]

    def install(source: str) -> str:
        count[0] += 1
        module = f"fake_fuzz_{count[0]}"
        root = tmp_path / "plugins" / module
        activate(monkeypatch, make_distribution(root, module.replace("_", "-"), module, source))
        default_registry.cache_clear()
        return module

    yield install
    default_registry.cache_clear()


# -- hostile plugins ---------------------------------------------------------------------

HOOK = "from rcmcal.plugin import hookimpl\n@hookimpl\ndef rcmcal_robots():\n    {body}\n"
BROKEN_PLUGINS = {
    "import-error": "raise ImportError('nope')",
    "syntax-error": "def (:",
    "name-error": "undefined_name",
    "recursion": "def f(): return f()\nf()",
    "system-exit": "raise SystemExit(0)",
    "sys-exit-code": "import sys\nsys.exit(5)",
    "keyboard-interrupt": "raise KeyboardInterrupt",
    "multiline-error": "raise ValueError('line one\\nline two\\nline three')",
    "hook-raises": HOOK.format(body="raise RuntimeError('boom')"),
    "hook-exits": HOOK.format(body="raise SystemExit(1)"),
    "hook-interrupts": HOOK.format(body="raise KeyboardInterrupt"),
    "hook-returns-dict": HOOK.format(body="return {'name': 'x'}"),
    "hook-returns-str": HOOK.format(body="return 'robot'"),
    "hook-returns-int": HOOK.format(body="return 3"),
    "hook-returns-none-items": HOOK.format(body="return [None]"),
    "hook-generator-raises": HOOK.format(body="yield from (1 / 0 for _ in [0])"),
    "hook-takes-arguments": "from rcmcal.plugin import hookimpl\n@hookimpl\ndef rcmcal_robots(config):\n"
    "    return []\n",
    "misspelt-hook": "from rcmcal.plugin import hookimpl\n@hookimpl\ndef rcmcal_robot():\n    return []\n",
    "unknown-hook": "from rcmcal.plugin import hookimpl\n@hookimpl\ndef rcmcal_cameras():\n    return []\n",
    "prints-and-raises": "print('noise on stdout')\nraise ImportError('after printing')",
}


@pytest.mark.parametrize("source", BROKEN_PLUGINS.values(), ids=BROKEN_PLUGINS.keys())
def test_a_broken_plugin_never_stops_the_listing(plugin, cli, source):
    module = plugin(source)
    done = cli("robots", "--json")
    assert done.code == 0, done.err
    assert {"eye5dof", "vs060"} <= {row["name"] for row in json.loads(done.out)}
    assert len(done.err_lines) == 1 and module in done.err and "skipped" in done.err, done.err


@pytest.mark.parametrize("source", BROKEN_PLUGINS.values(), ids=BROKEN_PLUGINS.keys())
def test_a_broken_plugin_in_strict_mode_is_one_line_exit_2(
    plugin, cli, source, monkeypatch, tmp_path
):
    module = plugin(source)
    monkeypatch.setenv("RCMCAL_STRICT_PLUGINS", "1")
    before = _snapshot(tmp_path)
    done = cli("trajectory", "eye5dof", "--plane", "xz", "-o", tmp_path / "t.csv")
    assert_one_line_exit_2(done, tmp_path, before)
    assert module in done.err


# -- hostile robot specs from a plugin ---------------------------------------------------

SPEC_PLUGIN = """
import math
from rcmcal.plugin import PlaneSpec, RobotSpec, hookimpl

@hookimpl
def rcmcal_robots():
    fields = dict(name="fuzz-arm", description="d", urdf={urdf!r}, tip_frame="needle_tip",
                  home=dict(shoulder=math.radians(30), elbow=math.radians(90),
                            wrist_pitch=math.radians(60)))
    fields.update({override})
    return [RobotSpec(**fields)]
"""


def _spec_cases() -> dict[str, str]:
    """Overrides of the example arm's RobotSpec (Python source), each breaking the contract."""
    nan, inf = "math.nan", "math.inf"
    cases = {
        "urdf-missing": "urdf='/nonexistent/arm.urdf'",
        "urdf-directory": "urdf='/'",
        "urdf-300-chars": "urdf='/tmp/' + 'u' * 300 + '.urdf'",
        "tip-frame-unknown": "tip_frame='needle_tp'",
        "tip-frame-none": "tip_frame=None",
        "tip-frame-int": "tip_frame=3",
        "tip-frame-hostile": f"tip_frame={hostile_names(Path('/x'))['close-and-run']!r}",
        "needle-axis-zero": "needle_axis=(0.0, 0.0, 0.0)",
        "needle-axis-nan": f"needle_axis=(0.0, 0.0, {nan})",
        "needle-axis-two": "needle_axis=(0.0, 1.0)",
        "needle-axis-str": "needle_axis='z'",
        "home-unknown-joint": "home={'knee': 0.1}",
        "home-nan": f"home={{'elbow': {nan}}}",
        "home-inf": f"home={{'elbow': {inf}}}",
        "home-bool": "home={'elbow': True}",
        "home-str": "home={'elbow': 'ninety'}",
        "home-outside-limits": "home={'elbow': 3.0}",
        "home-list": "home=[1, 2]",
        "alias-to-nothing": "aliases={'t1': 'holder.w'}",
        "alias-shadows": "aliases={'holder.z': 'holder.x'}",
        "aliases-list": "aliases=['t1']",
        "instrument-unknown": "instrument_parameters=('t9',)",
        "instrument-twice": "instrument_parameters=('holder.x', 'holder.x')",
        "instrument-str": "instrument_parameters='holder.x'",
        "planes-one": "planes=(PlaneSpec('xz', (0.0, 1.0, 0.0)),)",
        "planes-three": "planes=(PlaneSpec('a', (0.0, 1.0, 0.0)),) * 3",
        "planes-same-name": "planes=(PlaneSpec('a', (0.0, 1.0, 0.0)), PlaneSpec('a', (1.0, 0.0, 0.0)))",
        "planes-zero-normal": "planes=(PlaneSpec('p', (0.0, 0.0, 0.0)), PlaneSpec('q', (1.0, 0.0, 0.0)))",
        "planes-nan-normal": f"planes=(PlaneSpec('p', (0.0, {nan}, 0.0)), PlaneSpec('q', (1.0, 0.0, 0.0)))",
        "planes-misnamed": "planes=(PlaneSpec('xy', (0.0, 1.0, 0.0)), PlaneSpec('yz', (1.0, 0.0, 0.0)))",
        "planes-dicts": "planes=({'name': 'xz'}, {'name': 'yz'})",
        "needle-negative": "needle_length_m=-0.035",
        "needle-nan": f"needle_length_m={nan}",
        "needle-bool": "needle_length_m=True",
        "rcm-beyond-needle": "rcm_distance_m=0.05",
        "rcm-inf": f"rcm_distance_m={inf}",
        "rcm-zero": "rcm_distance_m=0.0",
    }
    return cases


SPEC_CASES = _spec_cases()


@pytest.mark.parametrize("override", SPEC_CASES.values(), ids=SPEC_CASES.keys())
def test_a_broken_robot_spec_is_one_line_exit_2_and_still_listed(plugin, cli, override, tmp_path):
    plugin(SPEC_PLUGIN.format(urdf=str(ARM_URDF), override=override))
    out = tmp_path / "out"
    out.mkdir()
    before = _snapshot(out)
    done = cli("trajectory", "fuzz-arm", "--plane", "xz", "-o", out / "t.csv")
    assert_one_line_exit_2(done, out, before)
    listing = cli("robots", "--json")
    assert listing.code == 0, listing.err
    assert "fuzz-arm" in {row["name"] for row in json.loads(listing.out)}


def test_the_unbroken_spec_plugin_works(plugin, cli, tmp_path):
    """The control case: the fuzzed plugin without an override calibrates fine."""
    plugin(SPEC_PLUGIN.format(urdf=str(ARM_URDF), override=""))
    done = cli("trajectory", "fuzz-arm", "--plane", "yz", "-o", tmp_path / "t.csv")
    assert done.code == 0, done.err
    assert (tmp_path / "t.csv").is_file()


# -- plugin robots whose URDF is malformed ----------------------------------------------

_ARM = ARM_URDF.read_text()
BAD_URDFS = {
    "empty": "",
    "binary": "\x00\x01\udcff",
    "not-xml": "hello",
    "not-a-robot": "<foo/>",
    "no-links": "<robot name='r'/>",
    "undefined-link": _ARM.replace('<child link="turret"/>', '<child link="nowhere"/>'),
    "nan-origin": _ARM.replace('xyz="0 0 0.200"', 'xyz="0 0 nan"'),
    "inf-limit": _ARM.replace('lower="-2.967"', 'lower="-inf"'),
    "bad-number": _ARM.replace('xyz="0 0 0.200"', 'xyz="0 0 abc"'),
    "external-entity": '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM '
    '"file:///etc/passwd">]><robot name="&x;"><link name="a"/></robot>',
}


@pytest.mark.parametrize("text", BAD_URDFS.values(), ids=BAD_URDFS.keys())
def test_a_plugin_robot_with_a_malformed_urdf(plugin, cli, tmp_path, text):
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(text, encoding="utf-8", errors="surrogateescape")
    plugin(SPEC_PLUGIN.format(urdf=str(urdf), override=""))
    out = tmp_path / "out"
    out.mkdir()
    done = cli("trajectory", "fuzz-arm", "--plane", "xz", "-o", out / "t.csv")
    assert_one_line_exit_2(done, out, set())
    listing = cli("robots", "--json")
    assert listing.code == 0, listing.err
    rows = {row["name"]: row for row in json.loads(listing.out)}
    assert rows["fuzz-arm"]["dof"] is None and rows["fuzz-arm"]["error"]
    assert rows["vs060"]["dof"] == 6


# -- hostile YAML robot specs ------------------------------------------------------------

GOOD_YAML = {
    "name": "yaml-arm",
    "urdf": str(ARM_URDF),
    "tip_frame": "needle_tip",
    "home": {"shoulder": 30, "elbow": 90, "wrist_pitch": 60},
    "instrument_parameters": ["holder.x", "holder.y", "needle.z"],
}
YAML_KEYS = (
    "name",
    "description",
    "urdf",
    "tip_frame",
    "needle_axis",
    "home",
    "aliases",
    "instrument_parameters",
    "planes",
    "needle_length_mm",
    "rcm_distance_mm",
    "format_version",
)
#: (key, value name) pairs a robot spec may hold: these are not errors
ACCEPTED = {
    ("description", "300-chars"),
    ("description", "newline-str"),
    ("name", "300-chars"),
    ("name", "newline-str"),
    ("home", "none"),
    ("home", "empty-str"),
    ("home", "zero"),
    ("aliases", "none"),
    ("aliases", "empty-str"),
    ("aliases", "zero"),
    ("instrument_parameters", "none"),
    ("instrument_parameters", "empty-str"),
    ("instrument_parameters", "zero"),
    ("planes", "none"),
}


def _yaml_cases() -> dict[str, str]:
    """Every key of a good spec set to every hostile value, plus malformed documents."""
    cases = {}
    for key in YAML_KEYS:
        for label, value in HOSTILE_VALUES.items():
            if (key, label) in ACCEPTED:
                continue
            document = {**GOOD_YAML, key: value}
            cases[f"{key}={label}"] = yaml.safe_dump(document)
    for key in ("name", "urdf", "tip_frame"):
        cases[f"without-{key}"] = yaml.safe_dump({k: v for k, v in GOOD_YAML.items() if k != key})
    cases.update(
        {
            "empty": "",
            "binary": "\x00\x01\x02\xff",
            "python-object": "!!python/object/apply:os.system ['touch injected']\n",
            "list": "- a\n- b\n",
            "unclosed": "name: [unclosed\n",
            "deep-nesting": "a: " + "[" * 500 + "]" * 500 + "\n",
            "unknown-key": yaml.safe_dump({**GOOD_YAML, "tip_fame": "x"}),
            "tab-indent": "name: a\n\turdf: b\n",
        }
    )
    return cases


YAML_CASES = _yaml_cases()


@pytest.mark.parametrize("text", YAML_CASES.values(), ids=YAML_CASES.keys())
def test_a_hostile_yaml_robot_spec_is_one_line_exit_2(cli, tmp_path, text):
    spec = tmp_path / "robot.yaml"
    spec.write_text(text, encoding="utf-8", errors="surrogateescape")
    before = _snapshot(tmp_path)
    done = cli("trajectory", spec, "--plane", "yz", "-o", tmp_path / "t.csv")
    assert_one_line_exit_2(done, tmp_path, before)
    assert not (tmp_path / "injected").exists() and not Path("injected").exists()


def test_the_good_yaml_spec_works(cli, tmp_path):
    spec = tmp_path / "robot.yaml"
    spec.write_text(yaml.safe_dump(GOOD_YAML))
    done = cli("trajectory", spec, "--plane", "yz", "-o", tmp_path / "t.csv")
    assert done.code == 0, done.err


# -- hostile names on the command line ---------------------------------------------------

NAMES = {**hostile_names(Path("/nonexistent/marker")), "1000-chars": "r" * 1000, "nul": "a\x00b"}


@pytest.mark.parametrize("name", NAMES.values(), ids=NAMES.keys())
@pytest.mark.parametrize("command", ["trajectory", "new-plugin"])
def test_a_hostile_robot_name_is_one_line_exit_2(cli, tmp_path, name, command):
    before = _snapshot(tmp_path)
    if command == "trajectory":
        done = cli("trajectory", name, "--plane", "xz", "-o", tmp_path / "t.csv")
    else:
        done = cli("new-plugin", name, "--urdf", ARM_URDF, "-o", tmp_path / "pkg")
    assert_one_line_exit_2(done, tmp_path, before)


# -- hostile checkpoints and weights -----------------------------------------------------


class _Reduce:
    """Unpickling calls ``function(*arguments)``."""

    def __init__(self, function, *arguments) -> None:  # noqa: ANN001
        self.function, self.arguments = function, arguments

    def __reduce__(self):  # noqa: ANN204
        return (self.function, self.arguments)


def _torch_zip_with_pickle(payload: bytes) -> bytes:
    """A torch zip file whose ``data.pkl`` is ``payload`` (a pickle torch's safe loader refuses
    with its advice to load it unsafely, which rcmcal never prints)."""
    import io
    import zipfile

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("file/data.pkl", payload)
        archive.writestr("file/version", "3\n")
        archive.writestr("file/byteorder", "little")
    return buffer.getvalue()


def _checkpoint_cases(marker: Path) -> dict[str, object]:
    """Name -> what to write: bytes as they are, anything else through ``torch.save``."""
    import os

    run = f"open({str(marker)!r}, 'w').write('ran')"
    return {
        "exec": {"model": _Reduce(exec, run)},
        "eval": [_Reduce(eval, f"({run}, 0)[1]")],
        "os-system": {"x": _Reduce(os.system, f"touch {marker}")},
        "nested": {"format": "rcmcal-unet", "state_dict": {"w": _Reduce(exec, run)}},
        "empty": b"",
        "text": b"not a torch file\n",
        "truncated-zip": b"PK\x03\x04" + b"\x00" * 20,
        "raw-pickle-exec": (b"cbuiltins\nexec\n(V" + run.encode() + b"\ntR."),
        "zip-pickle-bad-opcode": _torch_zip_with_pickle(
            b"\x80\x02(ios\nsystem\nVtouch " + str(marker).encode() + b"\n."
        ),
        "zip-pickle-unknown-opcode": _torch_zip_with_pickle(b"\x80\x02\xff."),
        "list": [1, 2, 3],
        "wrong-keys": {"model": [1], "epoch": "one"},
        "weights-wrong-widths": {"format": "rcmcal-unet", "version": 1, "widths": [-1, "a"]},
        "weights-no-state": {"format": "rcmcal-unet", "version": 1, "widths": [4, 8]},
        "weights-future": {"format": "rcmcal-unet", "version": 99, "widths": [4, 8]},
        "weights-bad-state": {
            "format": "rcmcal-unet",
            "version": 1,
            "widths": [4, 8],
            "state_dict": {"nope": 1},
        },
    }


CHECKPOINT_NAMES = list(_checkpoint_cases(Path("m")))
TINY = ["--synthetic", "2", "--held-out", "1", "--epochs", "1", "--crop", "64"]
TINY += ["--batch-size", "2", "--widths", "4,8", "--threads", "1"]


def _write_checkpoint(folder: Path, name: str) -> tuple[Path, Path]:
    torch = pytest.importorskip("torch")
    marker = folder / "payload-ran"
    content = _checkpoint_cases(marker)[name]
    path = folder / "in" / "file.pt"
    path.parent.mkdir()
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        torch.save(content, path)
    return path, marker


@pytest.mark.parametrize("name", CHECKPOINT_NAMES)
@pytest.mark.parametrize("how", ["--resume", "--init", "RCMCAL_UNET_WEIGHTS"])
def test_a_hostile_checkpoint_is_one_line_exit_2_and_runs_nothing(
    cli, tmp_path, monkeypatch, name, how
):
    path, marker = _write_checkpoint(tmp_path, name)
    out = tmp_path / "out"
    out.mkdir()
    if how == "RCMCAL_UNET_WEIGHTS":
        frames = tmp_path / "frames"
        frames.mkdir()
        import cv2
        import numpy as np

        for k in range(3):
            cv2.imwrite(str(frames / f"frame_{k:03d}.png"), np.full((64, 64), 200, np.uint8))
        monkeypatch.setenv("RCMCAL_UNET_WEIGHTS", str(path))
        before = _snapshot(tmp_path)
        done = cli(
            "evaluate",
            frames,
            "--pixel-size-mm",
            "0.01",
            "--needle-length-mm",
            "35",
            "--segmenter",
            "unet",
        )
        assert_one_line_exit_2(done, tmp_path, before)
    else:
        flags = ["--resume", "--checkpoint", path] if how == "--resume" else ["--init", path]
        before = _snapshot(tmp_path)
        done = cli("train", *TINY, *flags, "-o", out / "w.pt")
        assert_one_line_exit_2(done, tmp_path, before)
    assert not marker.exists(), "the payload ran"
    assert str(path) in done.err
    assert "weights_only" not in done.err, "torch's advice to load it unsafely"


def test_fuzz_case_counts():
    """The suite's size, by category (reported in the closing note of issue 15)."""
    counts = {
        "broken plugins (listing)": len(BROKEN_PLUGINS),
        "broken plugins (strict)": len(BROKEN_PLUGINS),
        "robot specs from a plugin": len(SPEC_CASES),
        "plugin robots with a malformed URDF": len(BAD_URDFS),
        "YAML robot specs": len(YAML_CASES),
        "names on the command line": 2 * len(NAMES),
        "checkpoints and weights": 3 * len(CHECKPOINT_NAMES),
    }
    assert all(counts.values()) and sum(counts.values()) >= 250, counts
    print(textwrap.indent(json.dumps(counts, indent=1), "  "))
