"""The U-Net backend: torch stays out of everything else, dataset format, training, weights.

Tests that need torch skip without it; the "torch missing" behaviour is checked in a
subprocess that hides torch (``sys.modules['torch'] = None``), whether or not it is installed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from rcmcal.unet import CLASS_NAMES, work_factor
from rcmcal.unet.data import (
    DatasetError,
    SyntheticConfig,
    list_dataset,
    normalize,
    read_pair,
    reduce_image,
    reduce_labels,
    scene_labels,
    synthetic_samples,
    write_dataset,
)

ROOT = Path(__file__).resolve().parents[2]
WEIGHTS = ROOT / "plugins" / "weights" / "unet.pt"
#: A seed no training run of the shipped weights used (training 0, held-out 1000003).
TEST_SEED = 424_242


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )


HIDE_TORCH = "import sys\nsys.modules['torch'] = None\n"
#: the unet plugin in the default registry (added by hand where the entry point is missing)
UNET_REGISTRY = """
import rcmcal.plugin.manager as P
import rcmcal_plugins.unet_segmenter as U
registry = P.build_registry()
if "unet" not in registry.segmenters:
    registry = P.build_registry(plugins=[(U, "unet", "rcmcal", "0")])
P.default_registry = lambda: registry
"""


# ---- torch stays out -------------------------------------------------------------------------


@pytest.mark.slow
def test_rcmcal_and_other_commands_never_import_torch() -> None:
    r = _run(
        """
        import sys
        import rcmcal, rcmcal.cli.main, rcmcal.unet, rcmcal.unet.data
        import rcmcal_plugins.unet_segmenter
        from rcmcal.cli.parser import build_parser
        build_parser()
        from rcmcal.cli.commands.vision import segmenter_rows
        segmenter_rows()
        assert "torch" not in sys.modules, "torch was imported"
        print("ok")
        """
    )
    assert r.returncode == 0, r.stderr
    assert "ok" in r.stdout


@pytest.mark.slow
def test_missing_torch_listed_unavailable_with_install_hint() -> None:
    r = _run(
        HIDE_TORCH
        + UNET_REGISTRY
        + textwrap.dedent(
            """
            import io, json, contextlib
            from rcmcal.cli.main import main
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                assert main(["segmenters", "--json"]) == 0
            rows = {r["name"]: r for r in json.loads(buf.getvalue())}
            assert rows["unet"]["available"] is False, rows
            from rcmcal.errors import RcmcalError
            from rcmcal.plugin.resolve import make_segmenter
            try:
                make_segmenter("unet")
            except RcmcalError as exc:
                print("ERR", exc)
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                code = main(["evaluate", ".", "--pixel-size-mm", "0.016",
                             "--needle-length-mm", "35", "--segmenter", "unet"])
            print("EVAL", code, err.getvalue().strip())
            with contextlib.redirect_stderr(err):
                code = main(["train", "--synthetic", "2"])
            print("TRAIN", code)
            print(err.getvalue())
            """
        )
    )
    assert r.returncode == 0, r.stderr
    assert "ERR segmenter 'unet' needs torch" in r.stdout
    assert "pip install 'rcmcal[unet]'" in r.stdout
    assert "EVAL 2 rcmcal: error: segmenter 'unet' needs torch" in r.stdout
    assert "TRAIN 2" in r.stdout and "rcmcal train needs torch" in r.stdout
    assert "Traceback" not in r.stdout + r.stderr


@pytest.mark.slow
def test_factory_with_broken_torch_says_how_to_install() -> None:
    r = _run(
        HIDE_TORCH
        + """
import rcmcal_plugins.unet_segmenter as U
from rcmcal.errors import RcmcalError
try:
    U.make_segmenter()
except RcmcalError as exc:
    print("ERR", exc)
"""
    )
    assert "ERR segmenter 'unet' needs torch" in r.stdout, r.stdout + r.stderr
    assert "rcmcal[unet]" in r.stdout


@pytest.mark.slow
def test_write_dataset_without_torch(tmp_path: Path) -> None:
    r = _run(
        HIDE_TORCH
        + f"""
from rcmcal.cli.main import main
assert main(["train", "--synthetic", "3", "--write-dataset", {str(tmp_path / "ds")!r}]) == 0
"""
    )
    assert r.returncode == 0, r.stderr
    assert len(list_dataset(tmp_path / "ds")) == 3


# ---- dataset ---------------------------------------------------------------------------------


def test_dataset_folder_round_trip(tmp_path: Path) -> None:
    root = write_dataset(tmp_path / "ds", 4, seed=3)
    meta = json.loads((root / "dataset.json").read_text())
    assert meta["classes"] == {"0": "background", "1": "needle", "2": "shoulder"}
    assert meta["generator"]["seed"] == 3
    pairs = list_dataset(root)
    assert [p.name for p, _ in pairs] == ["00000.png", "00001.png", "00002.png", "00003.png"]
    fresh = list(synthetic_samples(4, seed=3))
    for (ip, lp), (img, lab) in zip(pairs, fresh):
        image, labels = read_pair(ip, lp)
        assert np.array_equal(image, img) and np.array_equal(labels, lab)
        assert set(np.unique(labels)) <= {0, 1, 2}


def test_dataset_errors(tmp_path: Path) -> None:
    import cv2

    with pytest.raises(DatasetError, match="images/ and labels/"):
        list_dataset(tmp_path)
    (tmp_path / "images").mkdir()
    (tmp_path / "labels").mkdir()
    cv2.imwrite(str(tmp_path / "images" / "a.png"), np.zeros((20, 30), np.uint8))
    with pytest.raises(DatasetError, match="no label PNG"):
        list_dataset(tmp_path)
    cv2.imwrite(str(tmp_path / "labels" / "a.png"), np.full((20, 30), 5, np.uint8))
    (ip, lp) = list_dataset(tmp_path)[0]
    with pytest.raises(DatasetError, match="not a class"):
        read_pair(ip, lp)
    cv2.imwrite(str(tmp_path / "labels" / "a.png"), np.zeros((10, 30), np.uint8))
    with pytest.raises(DatasetError, match="its image"):
        read_pair(ip, lp)


def test_randomisation_covers_the_listed_factors() -> None:
    from rcmcal.unet.data import random_scene

    rng = np.random.default_rng(0)
    scenes = [random_scene(rng, SyntheticConfig()) for _ in range(300)]
    looks = [s["look"] for s in scenes]
    assert len({lk.gauge for lk in looks}) >= 6
    assert any(lk.color for lk in looks) and not all(lk.color for lk in looks)
    assert np.ptp([lk.background_level for lk in looks]) > 0.5
    assert np.ptp([lk.blur_sigma_px for lk in looks]) > 1.0
    assert any(s["jpeg_quality"] for s in scenes)
    assert {lk.bit_depth for lk in looks} == {8, 16}
    assert np.ptp([lk.hub_radius_m for lk in looks]) > 1e-3
    assert np.ptp([s["needle_length_m"] for s in scenes]) > 0.03


def test_labels_follow_the_geometry() -> None:
    from rcmcal.sim.looks import Look

    scene = {
        "look": Look(tip_bevel_m=0.0),
        "pixel_size_mm": 0.1,
        "shoulder_m": np.array([0.0, 0.0]),
        "direction": np.array([1.0, 0.0]),
        "needle_length_m": 0.005,
    }
    lab = scene_labels(scene, 301, 161)
    row = lab[80]  # the needle's axis: v = 80 is plane y = 0
    # shoulder at u = 150: hub behind it (u < 150), needle 50 px in front (tip at u = 200)
    assert row[149] == 2 and row[150] == 1 and row[199] == 1 and row[201] == 0
    assert row[59] == 0 and row[61] == 2  # hub length 9 mm = 90 px
    assert lab[80 - 3, 170] == 1 and lab[80 - 4, 170] == 0  # needle radius 0.32 mm
    assert lab[80 - 8, 148] == 2 and lab[80 - 10, 148] == 0  # hub front radius 0.9 mm


def test_reduction_maps_mask_pixels_to_image_centres() -> None:
    img = np.zeros((3036, 4024), np.uint8)
    k = work_factor(*img.shape)
    assert k == 8
    img[800:808, 1600:1608] = 255
    small = reduce_image(img, k)
    assert small.shape == (380, 503)
    ((i, j),) = np.argwhere(small == 255)
    assert (i * k + (k - 1) / 2, j * k + (k - 1) / 2) == (803.5, 1603.5)
    lab = np.zeros((3036, 4024), np.uint8)
    lab[:, :5] = 1
    assert reduce_labels(lab, 8)[0, 0] == 1 and reduce_labels(lab, 8)[0, 1] == 0
    x = normalize(small)
    assert x.shape == (380, 503, 3) and x.dtype == np.float32


# ---- torch -----------------------------------------------------------------------------------


def _tiny_sets(n_train: int = 6, n_val: int = 2):  # noqa: ANN202
    from rcmcal.unet.training_data import synthetic_set

    return synthetic_set(n_train, 5), synthetic_set(n_val, 6)


@pytest.mark.slow
def test_tiny_training_run_checkpoints_and_resumes(tmp_path: Path) -> None:
    pytest.importorskip("torch")
    import torch

    from rcmcal.unet.scoring import predict
    from rcmcal.unet.train_config import TrainConfig, TrainingError
    from rcmcal.unet.training import train
    from rcmcal.unet.weights import load_weights, save_weights, weights_document

    tr, va = _tiny_sets()
    config = TrainConfig(epochs=4, batch_size=3, crop_px=64, widths=(4, 8, 16), seed=1, threads=1)
    ckpt = tmp_path / "c.ckpt"

    def interrupt(entry: dict) -> None:
        if entry["epoch"] == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(tr, va, config, checkpoint=ckpt, progress=None, on_epoch=interrupt)
    state = torch.load(ckpt, weights_only=False)
    assert state["epoch"] == 1 and len(state["history"]) == 2
    res = train(tr, va, config, checkpoint=ckpt, resume=True, progress=None)
    assert [h["epoch"] for h in res.history] == [1, 2, 3, 4]
    assert all(np.isfinite(h["loss"]) for h in res.history)
    assert set(res.iou) == {"needle", "shoulder"}
    other = TrainConfig(epochs=6, batch_size=3, crop_px=64, widths=(4, 8, 16), seed=1, threads=1)
    with pytest.raises(TrainingError, match="made with epochs 4"):
        train(tr, va, other, checkpoint=ckpt, resume=True, progress=None)
    path = save_weights(tmp_path / "w.pt", weights_document(res.model, config, {"seed": 1}))
    model, doc = load_weights(path)
    assert doc["meta"] == {"seed": 1}
    a = predict(res.model, va[0].image)
    b = predict(model, va[0].image)
    assert np.array_equal(a, b)


@pytest.mark.slow
def test_train_command_tiny(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("torch")
    from rcmcal.cli.main import main

    out = tmp_path / "w.pt"
    code = main(
        [
            "train",
            "--synthetic",
            "4",
            "--held-out",
            "2",
            "--epochs",
            "1",
            "--crop",
            "64",
            "--batch-size",
            "2",
            "--widths",
            "4,8",
            "--seed",
            "2",
            "--threads",
            "1",
            "-o",
            str(out),
            "--json",
        ]
    )
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["output"] == str(out) and out.is_file()
    assert doc["seed"] == 2 and "--seed 2" in doc["command"]
    assert set(doc["held_out_iou"]) == {"needle", "shoulder"}
    assert Path(doc["checkpoint"]).is_file()
    assert json.loads(Path(f"{out}.json").read_text())["command"] == doc["command"]


@pytest.mark.slow
def test_train_command_on_a_dataset_folder(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("torch")
    from rcmcal.cli.main import main

    write_dataset(tmp_path / "ds", 4, seed=8)
    out = tmp_path / "lab.pt"
    args = ["train", str(tmp_path / "ds"), "--epochs", "1", "--crop", "64", "--init", "shipped"]
    args += ["--threads", "1"]
    assert main([*args, "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["train_samples"] == 3 and doc["held_out_samples"] == 1
    assert doc["init"].endswith("unet.pt") and doc["widths"] == [8, 16, 32, 64]


def test_train_command_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from rcmcal.cli.main import main

    assert main(["train"]) == 2
    assert "DATASET folder or --synthetic" in capsys.readouterr().err
    assert main(["train", str(tmp_path)]) == 2
    assert "images/ and labels/" in capsys.readouterr().err
    assert main(["train", "--synthetic", "2", "--widths", "a,b"]) == 2
    assert main(["train", "--synthetic", "2", "--crop", "30"]) == 2


# ---- the shipped weights ---------------------------------------------------------------------


def test_shipped_weights_small_and_documented() -> None:
    assert WEIGHTS.is_file()
    assert WEIGHTS.stat().st_size < 5 * 2**20
    meta = json.loads((WEIGHTS.parent / "unet.json").read_text())
    assert meta["command"].startswith("rcmcal train")
    assert "seed" in meta
    assert min(meta["held_out_iou"].values()) >= 0.9


@pytest.mark.slow
def test_shipped_weights_meet_the_iou_bar() -> None:
    pytest.importorskip("torch")
    from rcmcal.unet.data import prepare
    from rcmcal.unet.scoring import iou_counts, iou_of, predict
    from rcmcal.unet.weights import load_weights

    model, doc = load_weights(WEIGHTS)
    counts = np.zeros((len(CLASS_NAMES), 2), np.int64)
    for image, labels in synthetic_samples(30, TEST_SEED):
        small, lab, _ = prepare(image, labels)
        counts += iou_counts(predict(model, small), lab)
    iou = iou_of(counts)
    assert iou["needle"] >= 0.9 and iou["shoulder"] >= 0.9, iou


@pytest.fixture(scope="module")
def unet():  # noqa: ANN201
    pytest.importorskip("torch")
    from rcmcal.unet.inference import UNetSegmenter

    return UNetSegmenter()


def test_plugin_registers_and_builds_the_segmenter(unet) -> None:  # noqa: ANN001
    import rcmcal_plugins.unet_segmenter as U

    import rcmcal.plugin.manager as P

    registry = P.build_registry(plugins=[(U, "unet", "rcmcal", "0")], entry_points=False)
    spec = registry.segmenter("unet")
    assert spec.available and spec.requires == ("torch",)
    seg = spec.factory()
    assert callable(seg.segment) and seg.weights_path == WEIGHTS


@pytest.mark.slow
def test_full_resolution_frame_measured_sub_pixel(unet) -> None:  # noqa: ANN001
    from rcmcal.geometry.plane import Plane
    from rcmcal.sim.looks import LOOKS
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.vision.camera import plane_camera, plane_to_pixels
    from rcmcal.vision.observe import observe_frame

    plane = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    camera = plane_camera(plane, pixel_size_m=0.032e-3, width=2012, height=1518)
    for look, angle in ((LOOKS["default"], 200.0), (LOOKS["color-orange-hub"], 35.0)):
        d = np.array([np.cos(np.deg2rad(angle)), np.sin(np.deg2rad(angle))])
        shoulder = -0.0175 * d
        img = NeedleRenderer(camera, plane, look, 0).render(shoulder, d, 0.035)
        seg = unet.segment(img)
        assert seg.scale == 4.0 and seg.offset == 1.5
        obs = observe_frame(img, seg)
        assert obs.ok, obs.reason
        s_px = plane_to_pixels(camera, plane, shoulder[None])[0]
        assert np.linalg.norm(obs.shoulder_px - s_px) < 0.5
        d_px = np.array([d[0], -d[1]])
        o = obs.direction_px
        assert abs(np.degrees(np.arcsin(d_px[0] * o[1] - d_px[1] * o[0]))) < 0.05


def test_blank_and_bad_frames(unet) -> None:  # noqa: ANN001
    from rcmcal.vision.segment import SegmentationError

    assert unet.segment(np.zeros((400, 500), np.uint8)).reason.startswith("blank frame")
    flat = np.full((400, 500), 200, np.uint8)
    seg = unet.segment(flat)
    assert seg.reason is not None and not seg.needle_mask.any()
    with pytest.raises(SegmentationError):
        unet.segment(np.zeros((4, 4, 2), np.uint8))


@pytest.mark.slow
def test_evaluate_with_unet_matches_truth_and_opencv(unet) -> None:  # noqa: ANN001
    from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

    from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver, truth_of
    from rcmcal.vision.evaluate import evaluate_frames

    m = stage_maneuver(needle_angle=np.deg2rad(160.0), lateral_offset=0.2e-3, frames=9)
    truth = truth_of(m)
    frames, _, _ = render_plane_maneuver(m, pixel_size_m=0.032e-3, width=2012, height=1518)
    res_u = evaluate_frames(frames, pixel_size_mm=0.032, needle_length_mm=35.0, segmenter=unet)
    res_o = evaluate_frames(
        frames, pixel_size_mm=0.032, needle_length_mm=35.0, segmenter=OpenCVSegmenter()
    )
    assert res_u["frames_used"] == 9
    assert abs(res_u["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]) < 0.05
    assert abs(res_u["deviation_deg"] - truth["deviation_deg"]) < 0.1
    assert abs(res_u["rcm_to_tip_mm"] - res_o["rcm_to_tip_mm"]) < 0.02


def test_weights_from_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("torch")
    from rcmcal.errors import RcmcalError
    from rcmcal.unet.inference import WEIGHTS_ENV, UNetSegmenter

    monkeypatch.setenv(WEIGHTS_ENV, str(tmp_path / "missing.pt"))
    with pytest.raises(RcmcalError, match="not found"):
        UNetSegmenter()
    (tmp_path / "junk.pt").write_bytes(b"not a weights file")
    monkeypatch.setenv(WEIGHTS_ENV, str(tmp_path / "junk.pt"))
    with pytest.raises(RcmcalError, match="cannot read U-Net weights"):
        UNetSegmenter()
    assert os.environ[WEIGHTS_ENV].endswith("junk.pt")


# ---- checkpoints and weights carry tensors, not code -----------------------------------------


class _Payload:
    """Unpickling this runs ``exec``: it writes the marker file."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):  # noqa: ANN204
        return (exec, (f"open({str(self.marker)!r}, 'w').write('ran')",))


def crafted(tmp_path: Path, name: str = "crafted.pt") -> tuple[Path, Path]:
    """A torch file whose pickle would run code, and the marker that code would write."""
    torch = pytest.importorskip("torch")
    marker = tmp_path / "payload-ran"
    path = tmp_path / name
    torch.save({"model": _Payload(marker), "format": "rcmcal-unet"}, path)
    return path, marker


TINY = ["--synthetic", "2", "--held-out", "1", "--epochs", "1", "--crop", "64"]
TINY += ["--batch-size", "2", "--widths", "4,8", "--threads", "1"]


@pytest.mark.parametrize("flag", ["--resume", "--init"])
def test_a_crafted_checkpoint_is_refused_and_runs_nothing(tmp_path, cli, flag) -> None:
    path, marker = crafted(tmp_path)
    out = tmp_path / "w.pt"
    extra = ["--resume", "--checkpoint", str(path)] if flag == "--resume" else ["--init", str(path)]
    done = cli("train", *TINY, *extra, "-o", out)
    assert done.code == 2 and len(done.err_lines) == 1, done.err
    assert "refused" in done.err and str(path) in done.err and "Traceback" not in done.err
    assert not marker.exists()  # the payload never ran
    assert not out.exists() and not Path(f"{out}.json").exists()


def test_crafted_weights_from_the_environment_are_refused(tmp_path, monkeypatch) -> None:
    from rcmcal.errors import RcmcalError
    from rcmcal.unet.inference import WEIGHTS_ENV, UNetSegmenter

    path, marker = crafted(tmp_path)
    monkeypatch.setenv(WEIGHTS_ENV, str(path))
    with pytest.raises(RcmcalError, match="refused to read U-Net weights") as info:
        UNetSegmenter()
    assert "\n" not in str(info.value) and not marker.exists()


def test_a_checkpoint_with_wrong_contents_is_one_line(tmp_path, cli) -> None:
    torch = pytest.importorskip("torch")
    path = tmp_path / "odd.ckpt"
    torch.save({"model": [1, 2], "epoch": "one"}, path)
    done = cli("train", *TINY, "--resume", "--checkpoint", path, "-o", tmp_path / "w.pt")
    assert done.code == 2 and len(done.err_lines) == 1, done.err
    assert "checkpoint" in done.err and "'model' must be a dict" in done.err
