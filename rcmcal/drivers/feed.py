"""A camera's frames measured as they arrive, and the needle's depth through another camera.

:class:`FrameFeed` runs the shared vision pipeline (a
:class:`~rcmcal.vision.evaluate.FrameEvaluator`) over a camera's frames in a thread while the
robot moves, so only each frame's observation stays; :func:`side_camera_name` and
:func:`evaluate_with_depth` correct a plane's scale at the needle's depth measured by the other
plane's camera. The one frame-measurement source,
:class:`~rcmcal.drivers.rig_session.RigMeasurement`, is built from them.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator, Mapping
from typing import TYPE_CHECKING, Any

from rcmcal.contracts import CameraDriver, Frame
from rcmcal.errors import RcmcalError

if TYPE_CHECKING:
    from rcmcal.vision.evaluate import FrameEvaluator


#: Longest wait (s), after an interrupt or error, for the frames that had arrived to be kept.
DRAIN_WAIT_S = 10.0


class FrameFeed:
    """A camera's frames, measured in a thread as they arrive, while the robot moves.

    Each frame goes first to ``keep`` (a rig's spool, for an interrupt), then, unless
    :meth:`cancel` was called or measuring failed, to ``evaluator.add``: only its observation
    stays. A measuring error stops the measuring, not the reading (a live camera's frames must
    not pile up); it, or the camera's own error, is raised by :meth:`result`.
    """

    def __init__(
        self,
        frames: Iterator[Frame],
        evaluator: FrameEvaluator,
        keep: Callable[[Frame], None] | None = None,
    ) -> None:
        self.delivered = 0  #: frames the camera delivered
        self.timestamps_s: list[float] = []  #: per frame: the camera's clock, else the host's
        self._evaluator, self._keep = evaluator, keep
        self._measuring = True
        self._error: BaseException | None = None
        self._thread = threading.Thread(
            target=self._run, args=(frames,), name="rcmcal-measure", daemon=True
        )
        self._thread.start()

    def _run(self, frames: Iterator[Frame]) -> None:
        try:
            for frame in frames:
                if self._keep is not None:
                    self._keep(frame)
                self.timestamps_s.append(frame.camera_time_s or frame.host_time_s)
                self.delivered += 1
                if self._measuring:
                    try:
                        self._evaluator.add(frame.image)
                    except Exception as exc:  # noqa: BLE001 - raised by result()
                        self._error, self._measuring = exc, False
        except BaseException as exc:  # the camera's error: raised by result()
            self._error = self._error or exc

    def cancel(self) -> None:
        """Measure no more frames (they are still read and kept)."""
        self._measuring = False

    def join(self, timeout_s: float | None = None) -> None:
        """Wait (at most ``timeout_s``) until the camera's frames have ended."""
        self._thread.join(timeout_s)

    def finished(self) -> FrameEvaluator:
        """Wait for the last frame; the evaluator of every frame (its error raised here)."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._evaluator

    def result(self) -> dict[str, Any]:
        """Wait for the last frame; the evaluation (:meth:`FrameEvaluator.result`)."""
        return self.finished().result()

    def abandon(self, camera: CameraDriver) -> None:
        """After an interrupt or error: stop measuring, abort the camera and wait (at most
        :data:`DRAIN_WAIT_S`) for the frames that had arrived to be kept. Never raises an
        ``Exception``, so the first failure is the one reported."""
        self.cancel()
        try:
            camera.abort()
        except Exception:  # noqa: BLE001 - already unwinding from the first failure
            pass
        self.join(DRAIN_WAIT_S)
        self._evaluator.close()


def side_camera_name(cameras: Mapping[str, Any], plane: str) -> str | None:
    """The other plane whose camera measures this plane's needle depth: the first whose camera
    model (``camera_model``) shares a rig frame with this plane's; None: no correction."""
    model = getattr(cameras[plane], "camera_model", None)
    if model is None or not model.has_rig_pose:
        return None
    for name, other in cameras.items():
        other_model = getattr(other, "camera_model", None)
        if name != plane and other_model is not None and other_model.has_rig_pose:
            return name
    return None


def evaluate_with_depth(
    evaluator: FrameEvaluator,
    model: Any,
    side: tuple[str, FrameEvaluator, Any] | None,
) -> dict[str, Any]:
    """A plane's evaluation; with ``side`` (the other camera's name, evaluator and camera
    model) on the plane at the needle's depth it measured (:mod:`rcmcal.vision.needle_offset`).
    A depth it cannot measure is a warning on the evaluation, measured uncorrected."""
    from rcmcal.vision.needle_offset import needle_offset

    if side is None:
        return evaluator.result()
    name, side_evaluator, side_model = side
    try:
        offset = needle_offset(
            evaluator.observations(), model, side_evaluator.observations(), side_model, name
        )
    except RcmcalError as exc:
        evaluation = evaluator.result()
        evaluation["warnings"].append(f"the needle's depth is not corrected: {exc}")
        return evaluation
    return evaluator.result(offset)
