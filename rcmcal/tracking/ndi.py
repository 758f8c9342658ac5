"""NDI trackers (Polaris, Aurora, Vega) through scikit-surgerynditracker (``rcmcal[ndi]``).

:class:`NdiTracker` connects in :meth:`~NdiTracker.open` (one line when no tracker answers),
then between :meth:`~NdiTracker.start` and :meth:`~NdiTracker.stop` polls the first tool's pose
in a thread at ``rate_hz``; frames where the tool is out of view (NaN) are counted as skipped.
Poses are millimetres, as the tracker reports them.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from rcmcal.tracking.poses import PoseSeries, TrackingError
from rcmcal.tracking.tool import ToolDefinition

INSTALL_HINT = "pip install 'rcmcal[ndi]'"
TRACKER_TYPES = ("polaris", "aurora", "vega")


def _module() -> Any:
    try:
        from sksurgerynditracker import nditracker
    except ImportError:
        raise TrackingError(
            f"the ndi tracker needs scikit-surgerynditracker, which is not installed; {INSTALL_HINT}"
        ) from None
    return nditracker


class NdiTracker:
    """An NDI tracker (see the module docstring). ``rom``: the marker's ``.rom`` file (Polaris,
    Vega); ``serial_port`` (Polaris, Aurora; probed when empty) or ``ip_address`` and ``port``
    (Vega)."""

    tool: ToolDefinition | None = None

    def __init__(
        self,
        tracker_type: str = "polaris",
        rom: str | None = None,
        serial_port: str | None = None,
        ip_address: str | None = None,
        port: int = 8765,
        rate_hz: float = 60.0,
    ) -> None:
        if tracker_type not in TRACKER_TYPES:
            raise TrackingError(
                f"ndi tracker type {tracker_type!r}: one of {', '.join(TRACKER_TYPES)}"
            )
        if tracker_type != "aurora" and not rom:
            raise TrackingError(
                f"the ndi {tracker_type} tracker needs the marker's .rom file (rom=FILE)"
            )
        self.settings: dict[str, Any] = {"tracker type": tracker_type}
        if rom:
            self.settings["romfiles"] = [rom]
        if serial_port:
            self.settings["serial port"] = serial_port
        if ip_address:
            self.settings.update({"ip address": ip_address, "port": port})
        self.rate_hz = rate_hz
        self._device: Any = None
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        self._frames: list[np.ndarray] = []
        self._times: list[float] = []
        self._error: BaseException | None = None

    @property
    def where(self) -> str:
        s = self.settings
        place = s.get("ip address") or s.get("serial port") or "any serial port"
        return f"ndi {s['tracker type']} on {place}"

    def open(self) -> None:
        nditracker = _module()
        try:
            self._device = nditracker.NDITracker(self.settings)
        except Exception as exc:  # noqa: BLE001 - the library raises IOError, OSError, ValueError...
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0].rstrip(". ")
            raise TrackingError(
                f"no NDI tracker answered ({self.where}): {first}; check its cable, power and port"
            ) from None

    def close(self) -> None:
        device, self._device = self._device, None
        if device is not None:
            device.close()

    def start(self) -> None:
        if self._device is None:
            raise TrackingError(f"{self.where}: start() before open()")
        self._frames, self._times, self._error = [], [], None
        self._device.start_tracking()
        self._running.set()
        self._thread = threading.Thread(target=self._poll, name="rcmcal-ndi", daemon=True)
        self._thread.start()

    def _poll(self) -> None:
        period = 1.0 / self.rate_hz
        try:
            while self._running.is_set():
                _, stamps, _, tracking, _ = self._device.get_frame()
                self._frames.append(np.asarray(tracking[0], dtype=float))
                self._times.append(float(stamps[0]))
                time.sleep(period)
        except Exception as exc:  # noqa: BLE001 - raised by poses()
            self._error = exc

    def stop(self) -> None:
        self._running.clear()
        if self._thread is not None:
            self._thread.join()
        if self._device is not None:
            self._device.stop_tracking()

    def poses(self) -> PoseSeries:
        if self._error is not None:
            raise TrackingError(f"{self.where}: tracking failed: {self._error}")
        frames = np.array(self._frames).reshape(-1, 4, 4)
        seen = np.all(np.isfinite(frames.reshape(len(frames), -1)), axis=1)
        labels = tuple(f"ndi frame {k}" for k in np.flatnonzero(seen))
        times = np.array(self._times)[seen]
        return PoseSeries(frames[seen], times, labels, int((~seen).sum()))
