"""Fuzz every document rcmcal reads with files that are not documents (issue 24): devices,
FIFOs, folders, links to devices, sparse 100 MB files, binary data, alias bombs and deep
nesting; unsafe numbers in limits, tolerances, sigmas and measurements; foreign study folders.

Each case runs through the CLI in this process and must give exit 2, exactly one line on
stderr, nothing on stdout, no file written or changed, within 10 s and 1 GB more address
space (``RLIMIT_AS``: a bomb fails with MemoryError instead of growing). The non-slow part
takes one file of each category per reader; the whole sweep is marked slow.
"""

from __future__ import annotations

import contextlib
import json
import resource
import signal
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from rcmcal.cli.main import main
from tests.conftest import CliResult
from tests.hostile_inputs import alias_bomb, hostile_files

LIMIT_S = 10
LIMIT_BYTES = 1 << 30


@contextlib.contextmanager
def bounded() -> Iterator[dict]:
    """At most :data:`LIMIT_S` seconds (SIGALRM) and :data:`LIMIT_BYTES` more address space."""

    def fail(*_args: object) -> None:
        raise TimeoutError(f"still running after {LIMIT_S} s")

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as statm:
        used = int(statm.read().split()[0]) * resource.getpagesize()
    cap = used + LIMIT_BYTES if hard == resource.RLIM_INFINITY else min(hard, used + LIMIT_BYTES)
    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(LIMIT_S)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    took: dict = {}
    started = time.monotonic()
    try:
        yield took
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
        took["s"] = time.monotonic() - started


@pytest.fixture()
def cli(capfd):
    """The CLI in this process, stderr captured at the descriptor level (C libraries too)."""

    def run(*argv: object) -> CliResult:
        capfd.readouterr()
        with bounded() as took:
            try:
                code = main([str(a) for a in argv])
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 2
        out, err = capfd.readouterr()
        assert took["s"] < LIMIT_S, took
        return CliResult(code, out, err)

    return run


def snapshot(*folders: Path) -> dict[str, tuple[int, float]]:
    found = {}
    for folder in folders:
        for p in folder.rglob("*"):
            if p.is_file() and not p.is_symlink():
                info = p.stat()
                found[str(p)] = (info.st_size, info.st_mtime)
            else:
                found[str(p)] = (-1, 0.0)
    return found


def assert_refused(result: CliResult, *folders: Path, before: dict | None = None) -> None:
    assert result.code == 2, (result.code, result.err[-500:])
    assert len(result.err_lines) == 1, result.err[-2000:]
    assert result.err_lines[0].startswith("rcmcal: error: "), result.err
    assert "Traceback" not in result.err and result.out == ""
    assert len(result.err_lines[0]) < 600, result.err_lines[0]
    if before is not None:
        assert snapshot(*folders) == before, "a file was written or changed"


# -- the documents and the commands that read them -------------------------------------------


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> dict[str, Path]:
    """Valid inputs for the documents a case does not make hostile."""
    folder = tmp_path_factory.mktemp("good")
    protocol = folder / "p.yaml"
    assert main(["protocol", "eye5dof", "-o", str(protocol)]) == 0
    measured = folder / "m.json"
    measured.write_text(json.dumps({"rcm_to_tip_mm": 20.1, "deviation_deg": 0.2}))
    frames = folder / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "frame_0000.png"), np.full((48, 64), 200, np.uint8))
    return {"protocol": protocol, "measured": measured, "frames": frames}


def _study(good: dict, out: Path, *flags: object) -> list[object]:
    return ["study", "eye5dof", "--protocol", good["protocol"], "--samples", "1", *flags,
            "-o", out]  # fmt: skip


#: reader -> argv builder (the hostile path, the valid inputs, the output folder)
READERS: dict[str, Callable[[Path, dict, Path], list[object]]] = {
    "rig": lambda p, g, o: ["calibrate", "eye5dof", "--rig", p, "-o", o / "c.urdf"],
    "joint limits": lambda p, g, o: ["trajectory", "eye5dof", "--plane", "xz",
                                     "--joint-limits", p, "-o", o / "t.csv"],
    "robot spec": lambda p, g, o: ["trajectory", p, "--plane", "xz", "-o", o / "t.csv"],
    "URDF": lambda p, g, o: ["protocol", p, "-o", o / "p.yaml"],
    "protocol": lambda p, g, o: ["update", "--protocol", p, "--measured", f"xz={g['measured']}",
                                 "-o", o / "n.urdf"],
    "measured": lambda p, g, o: ["update", "--protocol", g["protocol"], "--measured", f"xz={p}",
                                 "-o", o / "n.urdf"],
    "camera": lambda p, g, o: ["evaluate", g["frames"], "--camera", p, "--needle-length-mm", "35"],
    "tolerances": lambda p, g, o: _study(g, o / "s", "--tolerances", p),
    "fast model": lambda p, g, o: _study(g, o / "s", "--fast-model", p),
    "bag": lambda p, g, o: ["evaluate", p, "--image-topic", "/x", "--pixel-size-mm", "0.1",
                            "--needle-length-mm", "35"],
}  # fmt: skip
YAML_READERS = (
    "rig",
    "joint limits",
    "robot spec",
    "protocol",
    "camera",
    "tolerances",
    "fast model",
)
FILE_KINDS = ("device /dev/zero", "device /dev/urandom", "fifo", "directory", "link to /dev/zero",
              "sparse 100 MB", "binary: random", "binary: nul bytes", "binary: latin-1",
              "binary: png")  # fmt: skip
FAST_KINDS = ("device /dev/zero", "fifo", "binary: random")
DOCUMENTS = {
    "alias bomb": alias_bomb(9),
    "deep nesting 5000": "a: " + "[" * 5000 + "]" * 5000 + "\n",
    "deep nesting 100": "a: " + "{b: " * 100 + "1" + "}" * 100 + "\n",
}


def _paths(tmp_path: Path, suffix: str) -> dict[str, Path]:
    made = hostile_files(tmp_path / "hostile")
    # the readers pick a file's kind by its suffix: give each path theirs, through a link
    out = {}
    for label, path in made.items():
        link = tmp_path / "hostile" / f"as-{label.replace(' ', '_').replace('/', '_')}{suffix}"
        link.symlink_to(path)
        out[label] = link
    return out


def _suffix(reader: str) -> str:
    return {"URDF": ".urdf", "measured": ".json", "bag": ".mcap"}.get(reader, ".yaml")


def _file_case(cli, tmp_path: Path, good: dict, reader: str, kind: str) -> None:
    path = _paths(tmp_path, _suffix(reader))[kind]
    out = tmp_path / "out"
    out.mkdir()
    before = snapshot(out, good["frames"])
    assert_refused(cli(*READERS[reader](path, good, out)), out, good["frames"], before=before)


@pytest.mark.parametrize("kind", FAST_KINDS)
@pytest.mark.parametrize("reader", sorted(READERS))
def test_a_hostile_file_is_one_line(cli, tmp_path, good, reader, kind):
    _file_case(cli, tmp_path, good, reader, kind)


@pytest.mark.slow
@pytest.mark.parametrize("kind", [k for k in FILE_KINDS if k not in FAST_KINDS])
@pytest.mark.parametrize("reader", sorted(READERS))
def test_every_hostile_file_is_one_line(cli, tmp_path, good, reader, kind):
    _file_case(cli, tmp_path, good, reader, kind)


@pytest.mark.parametrize("document", sorted(DOCUMENTS))
@pytest.mark.parametrize("reader", YAML_READERS)
def test_a_bomb_or_deep_document_is_one_line(cli, tmp_path, good, reader, document):
    path = tmp_path / "doc.yaml"
    path.write_text(DOCUMENTS[document])
    out = tmp_path / "out"
    out.mkdir()
    before = snapshot(tmp_path)
    assert_refused(cli(*READERS[reader](path, good, out)), tmp_path, before=before)


@pytest.mark.parametrize("text", ["[" * 100000 + "]" * 100000, '{"a": ' * 100 + "1" + "}" * 100])
def test_deep_json_is_one_line(cli, tmp_path, good, text):
    path = tmp_path / "m.json"
    path.write_text(text)
    before = snapshot(tmp_path)
    assert_refused(cli(*READERS["measured"](path, good, tmp_path)), tmp_path, before=before)


# -- unsafe numbers -------------------------------------------------------------------------------

LIMITS = {
    "acceleration 5e-324": {"max_acceleration": 5e-324},
    "acceleration 1e300": {"max_acceleration": 1e300},
    "velocity 1e-300": {"max_velocity": 1e-300},
    "velocity 1e300": {"max_velocity": 1e300},
    "position 1e300": {"has_position_limits": True, "min_position": -1e300, "max_position": 1.0},
    "positions reversed": {"min_position": 1.0, "max_position": -1.0},
}
NUMBERS = {
    **{f"joint limits: {k}": ("joint limits", {"joint_limits": {"theta1": v}}) for k, v in LIMITS.items()},
    "tolerances: sigma 1e300": ("tolerances", {"parameters": {"d5": {"sigma": 1e300}}}),
    "tolerances: sigma 5e-324": ("tolerances", {"parameters": {"d5": {"sigma": 5e-324}}}),
    "tolerances: half_width 1e300": ("tolerances", {"parameters": {"d5": {"distribution": "uniform", "half_width": 1e300}}}),
    "fast model: sigma 1e300": ("fast model", {"planes": {"xz": {"position_sigma_mm": 1e300}}}),
    "fast model: gain 1e300": ("fast model", {"planes": {"xz": {"position_gain": -1e300}}}),
    "fast model: rcm distance 5e-324": ("fast model", {"planes": {}, "rcm_distance_mm": 5e-324}),
    "fast model: camera a list": ("fast model", {"planes": {}, "camera": [1, 2]}),
    "rig: tolerance 1e300": ("rig", {"tolerance": {"position_mm": 1e300}}),
    "rig: tolerance 5e-324": ("rig", {"tolerance": {"deviation_deg": 5e-324}}),
}  # fmt: skip
MEASURED = {
    "10**400": '{"rcm_to_tip_mm": 1' + "0" * 400 + ', "deviation_deg": 0.1}',
    "1e400": '{"rcm_to_tip_mm": 1e400, "deviation_deg": 0.1}',
    "-1e300": '{"rcm_to_tip_mm": -1e300, "deviation_deg": 0.1}',
    "deviation 1e6": '{"rcm_to_tip_mm": 20, "deviation_deg": 1e6}',
}
FLAGS = {
    "--samples-per-cycle 10**11": ["--samples-per-cycle", str(10**11)],
    "--samples-per-cycle 7": ["--samples-per-cycle", "7"],
    "--repetitions 10**9": ["--repetitions", str(10**9)],
    "--amplitude-deg 1e300": ["--amplitude-deg", "1e300"],
    "--amplitude-deg nan": ["--amplitude-deg", "nan"],
}


@pytest.mark.parametrize("case", sorted(NUMBERS))
def test_an_unsafe_number_is_one_line(cli, tmp_path, good, case):
    reader, document = NUMBERS[case]
    path = tmp_path / "doc.yaml"
    path.write_text(yaml.safe_dump(document))
    out = tmp_path / "out"
    out.mkdir()
    before = snapshot(tmp_path)
    result = cli(*READERS[reader](path, good, out))
    assert_refused(result, tmp_path, before=before)
    assert "within" in result.err or "must be a mapping" in result.err or "above" in result.err


@pytest.mark.parametrize("case", sorted(MEASURED))
def test_an_unsafe_measurement_is_one_line(cli, tmp_path, good, case):
    path = tmp_path / "m.json"
    path.write_text(MEASURED[case])
    before = snapshot(tmp_path)
    assert_refused(cli(*READERS["measured"](path, good, tmp_path)), tmp_path, before=before)


@pytest.mark.parametrize("case", sorted(FLAGS))
def test_an_unbounded_trajectory_flag_is_one_line(cli, tmp_path, case):
    before = snapshot(tmp_path)
    result = cli("trajectory", "eye5dof", "--plane", "xz", *FLAGS[case], "-o", tmp_path / "t.csv")
    assert_refused(result, tmp_path, before=before)


@pytest.mark.parametrize("velocity", ["1e-300", "5e-324", "1e-9"])
def test_a_trajectory_of_implausible_duration_is_never_written(cli, tmp_path, velocity):
    from tests.hostile_inputs import ARM_URDF

    urdf = tmp_path / "slow.urdf"
    urdf.write_text(ARM_URDF.read_text().replace('velocity="3"', f'velocity="{velocity}"'))
    before = snapshot(tmp_path)
    result = cli("trajectory", urdf, "--plane", "xz", "-o", tmp_path / "t.csv")
    assert_refused(result, tmp_path, before=before)
    assert "finite" in result.err or "would last" in result.err


# -- foreign study folders ------------------------------------------------------------------------

META = {
    "a list": "[1, 2, 3]\n",
    "no settings": json.dumps({"format_version": 1, "robot": "eye5dof", "urdf_checksum": "x",
                               "protocol_digest": "y"}),
    "format 2": json.dumps({"format_version": 2}),
    "empty": "",
    "binary": "\udcff\udcfe\x00",
    "deep": "[" * 100000 + "]" * 100000,
    "another robot": json.dumps({"format_version": 1, "robot": "vs060", "urdf_checksum": "x",
                                 "protocol_digest": "y", "settings": {
                                     "tolerance": {"position_mm": 1, "deviation_deg": 1},
                                     "method": "rules", "max_iterations": 1,
                                     "max_step": {"mm": 1, "deg": 1}, "tolerances": {},
                                     "camera": {"width": 1, "height": 1, "pixel_size_mm": 1,
                                                "segmenter": "opencv"}}}),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(META))
def test_a_foreign_study_json_is_one_line(cli, tmp_path, good, case):
    study = tmp_path / "study"
    study.mkdir()
    (study / "study.json").write_text(META[case], encoding="utf-8", errors="surrogateescape")
    (study / "samples.csv").write_text("seed,success\n1,1\n")
    before = snapshot(tmp_path)
    assert_refused(cli(*_study(good, study, "--resume")), tmp_path, before=before)


def test_a_samples_table_without_its_study_json_is_never_appended_to(cli, tmp_path, good):
    study = tmp_path / "study"
    study.mkdir()
    (study / "samples.csv").write_text("name,colour\nalice,blue\n")
    before = snapshot(tmp_path)
    result = cli(*_study(good, study))
    assert_refused(result, tmp_path, before=before)
    assert "samples.csv" in result.err


class InProcess:
    """An executor running the chunks here (no cluster to start)."""

    workers = 1

    def warm_up(self, *_args: object) -> dict:
        return {}

    def map_chunks(self, task, config, seeds):  # noqa: ANN001, ANN201
        yield task(config, [int(s) for s in seeds])

    def close(self) -> None:
        pass


@pytest.fixture(scope="module")
def one_sample_study(good, tmp_path_factory) -> Path:
    """A finished one-sample study of eye5dof (run in this process, once)."""
    import rcmcal.cli.commands.study as command

    study = tmp_path_factory.mktemp("study") / "study"
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(command, "_executor", lambda args: InProcess())
        assert main([str(a) for a in _study(good, study, "--json")]) == 0
    return study


@pytest.mark.slow  # a real one-sample study first (~20 s); test_the_store_refuses_... is fast
@pytest.mark.parametrize("header", ["name,colour", "seed,success,converged", ""])
def test_resume_refuses_a_foreign_samples_table(cli, tmp_path, good, one_sample_study, header):
    """A study of this robot and settings, whose samples.csv was replaced: --resume names the
    difference and appends nothing (it used to append empty rows and count 0 samples)."""
    import shutil

    study = tmp_path / "study"
    shutil.copytree(one_sample_study, study)
    table = study / "samples.csv"
    table.write_text(f"{header}\nalice,blue\n" if header else "alice,blue\n")
    before = snapshot(tmp_path)
    argv = _study(good, study, "--resume")
    argv[argv.index("--samples") + 1] = "2"
    result = cli(*argv)
    assert_refused(result, tmp_path, before=before)
    assert "not this study's table" in result.err and "samples.csv" in result.err


def test_the_store_refuses_a_foreign_header(tmp_path):
    """The table's header is checked on --resume and again before any row is appended."""
    from rcmcal.errors import RcmcalError
    from rcmcal.study.store import ResultStore

    store = ResultStore(tmp_path)
    store.samples_path.write_text("name,colour\nalice,blue\n")
    with pytest.raises(RcmcalError, match="column 1 is 'name', expected 'seed'"):
        store.check_header(["seed", "success"])
    with pytest.raises(RcmcalError, match="not this study's table"):
        store.append([{"seed": 1, "success": 1}])
    assert store.samples_path.read_text() == "name,colour\nalice,blue\n"
    store.samples_path.write_text("seed,success\n")
    store.append([{"seed": 1, "success": 1}])
    store.close()
    assert store.samples_path.read_text() == "seed,success\n1,1\n"


def test_the_sample_columns_are_a_sample_rows_keys(fast_config):
    from rcmcal.study.runner import run_sample, sample_columns

    assert list(run_sample(fast_config, 3)) == sample_columns(fast_config)


# -- what must be accepted ------------------------------------------------------------------------


def test_yaml_1_2_floats_are_read_as_floats(tmp_path):
    from rcmcal.documents import read_yaml_file
    from rcmcal.errors import RcmcalError

    path = tmp_path / "f.yaml"
    path.write_text("a: 1.0e308\nb: 1e5\nc: -2E-3\nd: 1_000\ne: 1e\n")
    assert read_yaml_file(path, "file", RcmcalError) == {
        "a": 1e308, "b": 1e5, "c": -2e-3, "d": 1000, "e": "1e"}  # fmt: skip


def test_a_fixed_joint_with_a_mimic_is_accepted(cli, tmp_path):
    """PAL's TALOS gripper: Pinocchio and ROS ignore a fixed joint's <mimic>; so does rcmcal."""
    from tests.hostile_inputs import ARM_URDF

    urdf = tmp_path / "talos_like.urdf"
    urdf.write_text(ARM_URDF.read_text().replace(
        '<joint name="holder" type="fixed">',
        '<joint name="holder" type="fixed"><mimic joint="waist" multiplier="-1" offset="0"/>'))  # fmt: skip
    result = cli("trajectory", urdf, "--plane", "xz", "-o", tmp_path / "t.csv")
    assert result.code == 0, result.err
    assert (tmp_path / "t.csv").is_file()


def test_quote_is_bounded_whatever_the_value():
    from rcmcal.documents import quote

    started = time.monotonic()
    shared = [1] * 9
    for _ in range(12):
        shared = [shared] * 9  # 9**13 leaves through shared lists
    for value in (shared, 10**5000, "x" * 10**7, {"k": list(range(10**6))}):
        assert len(quote(value)) <= 60
    assert time.monotonic() - started < 1.0


def fuzz_counts() -> dict[str, int]:
    """Cases per category (the closing note of issue 24; printed by the test below)."""
    return {
        "devices, FIFOs and folders as documents": len(READERS) * 6,
        "binary documents": len(READERS) * 4,
        "alias bombs and depth": len(YAML_READERS) * len(DOCUMENTS) + 2,
        "unsafe numbers": len(NUMBERS) + len(MEASURED) + len(FLAGS) + 3,
        "foreign study folders": len(META) + 3 + 3,
        "frames and feature files": len(BAD_FRAMES) + 3,
    }


def test_fuzz_case_counts():
    counts = fuzz_counts()
    assert sum(counts.values()) >= 140, counts
    print(json.dumps(counts, indent=1))


# -- frames and feature files -------------------------------------------------------------------

BAD_FRAMES = {
    "nan float": np.full((8, 8), np.nan),
    "inf float": np.full((8, 8, 3), np.inf, np.float32),
    "empty": np.zeros((0, 8), np.uint8),
    "one dimension": np.zeros(8, np.uint8),
    "five channels": np.zeros((8, 8, 5), np.uint8),
    "strings": np.full((8, 8), "x"),
    "a list": [[1, 2], [3, 4]],
}


@pytest.mark.parametrize("case", sorted(BAD_FRAMES))
def test_a_plugins_bad_frame_is_never_written(tmp_path, case):
    from rcmcal.drivers.frames import CameraDeviceError, Frame
    from rcmcal.drivers.record import write_frames

    frames = [Frame(np.zeros((8, 8), np.uint8), 0, 0.0), Frame(BAD_FRAMES[case], 1, 0.1)]
    with pytest.raises(CameraDeviceError, match="camera frame 1 is not an image"):
        write_frames(frames, tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("content", ["", "\n\n", "# {05D8C294-F295-4dfb-9D01-096BD04049F4}\n"])
def test_an_empty_pylon_feature_file_is_refused(tmp_path, content):
    from rcmcal_plugins.basler_camera import BaslerCamera

    from rcmcal.drivers.frames import CameraDeviceError

    pfs = tmp_path / "empty.pfs"
    pfs.write_text(content)
    with pytest.raises(CameraDeviceError, match="holds no features"):
        BaslerCamera(pfs=str(pfs))
    with pytest.raises(CameraDeviceError, match="FIFO|device"):
        BaslerCamera(pfs="/dev/zero")
