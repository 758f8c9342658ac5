"""``rcmcal simulate``: the frames of one maneuver, rendered from the exact geometry of the
physical robot, with the truth beside them.

The nominal software model commands a symmetric pivot in a plane; the physical robot (nominal
plus a perturbation) executes it; the plane's simulated camera renders each sample. The folder
gets ``frame_0000.png ...``, the true camera file and ``truth.json``, all or nothing.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.robot.setup import RobotSetup
from rcmcal.sim.scene import CameraSettings
from rcmcal.sim.world import SimulatedSession
from rcmcal.units import user_scale

#: The paper's maneuver repeats the pivot twice.
REPETITIONS = 2
MIN_FRAMES = 16  #: two pivots of at least 8 samples each
MAX_FRAMES = 10_000
MIN_IMAGE_SIZE, MAX_IMAGE_SIZE = 64, 16_384
#: The true camera file ``simulate`` writes beside the frames (``evaluate --camera``).
CAMERA_FILE = "camera.yaml"
FRAME_PATTERN = re.compile(r"^frame_\d+\.png$")


@dataclass(frozen=True)
class ManeuverFrames:
    """What :func:`simulate_maneuver` renders: the plane, the frame count, the pivot amplitude
    (degrees), the camera, the noise seed and the physical errors ``{URDF name: SI delta}``."""

    plane: str
    frames: int = 60
    amplitude_deg: float = 6.0
    camera: CameraSettings = field(default_factory=CameraSettings)
    seed: int = 0
    perturbation: Mapping[str, float] = field(default_factory=dict)

    def check(self, setup: RobotSetup) -> None:
        """Raise RcmcalError naming the argument that is out of range."""
        if not MIN_FRAMES <= self.frames <= MAX_FRAMES:
            raise RcmcalError(
                f"frames must be within [{MIN_FRAMES}, {MAX_FRAMES}], got {self.frames}"
            )
        for name in ("width", "height"):
            value = getattr(self.camera, name)
            if not MIN_IMAGE_SIZE <= value <= MAX_IMAGE_SIZE:
                raise RcmcalError(
                    f"image {name} must be within [{MIN_IMAGE_SIZE}, {MAX_IMAGE_SIZE}], got {value}"
                )
        size = self.camera.pixel_size_mm
        if not (math.isfinite(size) and size > 0):
            raise RcmcalError(f"pixel_size_mm must be finite and positive, got {size}")
        if not (0 < self.amplitude_deg < 60):
            raise RcmcalError(f"amplitude_deg must be within (0, 60), got {self.amplitude_deg}")
        names = [s.name for s in setup.plane_specs]
        if self.plane not in names:
            raise RcmcalError(
                f"unknown plane {self.plane!r} (this robot's planes: {', '.join(names)})"
            )


def check_frame_folder(out: Path, overwrite: bool = False) -> None:
    """Refuse a folder that is a file, holds images other than ``frame_*.png`` (``evaluate``
    would mix maneuvers), or holds frames of another maneuver unless ``overwrite``."""
    from rcmcal.errors import OutputError
    from rcmcal.vision.frames import IMAGE_EXTENSIONS

    if out.exists() and not out.is_dir():
        raise OutputError(f"output {out} exists and is not a folder")
    if not out.is_dir():
        return
    images = [p for p in out.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS]
    others = sorted(p.name for p in images if not FRAME_PATTERN.match(p.name))
    if others:
        raise OutputError(
            f"output {out} holds other images ({others[0]}{', ...' if len(others) > 1 else ''}); "
            "give an empty folder, so that `rcmcal evaluate` does not mix maneuvers"
        )
    if (images or (out / "truth.json").exists()) and not overwrite:
        raise OutputError(
            f"output {out} already holds {len(images)} frames of a maneuver; give an empty "
            "folder, or --overwrite to replace them"
        )


def _publish(staging: Path, out: Path) -> None:
    """Move the complete frames from ``staging`` to ``out`` (replacing its old frames)."""
    if not out.exists():
        os.replace(staging, out)
        return
    for old in out.iterdir():
        if FRAME_PATTERN.match(old.name) or old.name == "truth.json":
            old.unlink()
    for new in sorted(staging.iterdir()):
        os.replace(new, out / new.name)
    staging.rmdir()


def _render(
    setup: RobotSetup,
    job: ManeuverFrames,
    folder: Path,
    look: Any,
    progress: Callable[[int, int], None] | None,
) -> dict[str, Any]:
    from rcmcal.documents import to_json_text
    from rcmcal.files import atomic_write_text
    from rcmcal.geometry.estimate import estimate_rcm
    from rcmcal.sim.frame_files import write_frames
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.vision.camera_files import save_camera_model

    session = SimulatedSession(setup, dict(job.perturbation), job.camera)
    samples = job.frames - 1 if job.frames % 2 == 1 else job.frames
    maneuver = setup.controller().maneuver(
        job.plane,
        np.asarray(setup.plane_spec(job.plane).normal, float),
        amplitude_rad=math.radians(job.amplitude_deg),
        repetitions=REPETITIONS,
        samples_per_cycle=samples // REPETITIONS,
    )
    q = maneuver.q[: job.frames]  # an even count drops the closing sample (the same as the first)
    session.robot.execute(maneuver.joint_names, maneuver.times_s[: job.frames], q)
    shoulders, directions = session.scene.plane_geometry(job.plane, q)
    est = estimate_rcm(shoulders, directions, setup.needle_length_m)
    camera = session.scene.camera(job.plane)
    plane = session.scene.world_plane(job.plane)
    renderer = NeedleRenderer(camera, plane, look, job.seed, solids=job.camera.solids)
    images = session.scene.render_with(renderer, job.plane, q)
    write_frames(folder, _counted(images, len(q), progress))
    save_camera_model(folder / CAMERA_FILE, session.scene.camera_model(job.plane))
    truth = {
        "plane": job.plane,
        "pixel_size_mm": float(job.camera.pixel_size_mm),
        "needle_length_mm": float(setup.needle_length_m * 1e3),
        "rcm_to_tip_mm": float(est.rcm_to_tip * 1e3),
        "deviation_deg": float(math.degrees(est.deviation_rad)),
        "perturbation": {
            setup.display(n): d / user_scale(setup.model, n) for n, d in job.perturbation.items()
        },
        "frames": int(len(q)),
        "width": int(job.camera.width),
        "height": int(job.camera.height),
        "amplitude_deg": float(job.amplitude_deg),
        "seed": int(job.seed),
        "robot": setup.name,
        "camera": camera.to_dict(),
        "camera_file": CAMERA_FILE,
    }
    atomic_write_text(folder / "truth.json", to_json_text(truth))
    return truth


def _counted(
    images: Iterator[np.ndarray], total: int, progress: Callable[[int, int], None] | None
) -> Iterator[np.ndarray]:
    """``images``, calling ``progress(done, total)`` as each one has been written."""
    for done, image in enumerate(images):
        if progress and done:
            progress(done, total)
        yield image
    if progress:
        progress(total, total)


def simulate_maneuver(
    setup: RobotSetup,
    job: ManeuverFrames,
    output: str | Path,
    overwrite: bool = False,
    look: Any = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Render one maneuver to ``output/frame_0000.png ...`` and ``truth.json``.

    The nominal software model commands a symmetric pivot in ``job.plane``; the physical robot
    (nominal plus ``job.perturbation``) executes it; the plane's simulated camera renders each
    sample; ``progress(done, total)`` is called as each frame has been written.
    ``truth.json`` comes from the exact geometry, never from the images. Everything is
    rendered into a temporary sibling folder first and moved into ``output`` only once complete:
    a failure (full disk, interrupt) leaves nothing.

    Returns:
        The truth document (also written as ``truth.json``).
    Raises:
        RcmcalError: an argument out of range; OutputError: ``output`` cannot take the frames
            (see :func:`check_frame_folder`) or cannot be written.
    """
    from rcmcal.errors import OutputError
    from rcmcal.files import staged_folder

    job.check(setup)
    out = Path(output)
    check_frame_folder(out, overwrite)
    try:
        with staged_folder(out, _publish) as staging:
            truth = _render(setup, job, staging, look, progress)
    except OutputError:
        raise
    except Exception as exc:  # noqa: BLE001 - a frame not written (a full disk), among others
        if isinstance(exc, RcmcalError) and "cannot write" not in str(exc):
            raise
        raise OutputError(f"cannot write {out}: {exc}") from None
    return truth
