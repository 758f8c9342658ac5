"""Builtin camera driver ``basler``: Basler cameras through pypylon (``pip install 'rcmcal[basler]'``).

The paper's rig uses two acA4024-29u (4024 x 3036, 15 fps). Settings come from a pylon feature
file (``pfs``, saved by pylon Viewer) and then from the explicit options, which win. Pixel
formats Mono8 (gray), BayerRG8 and RGB8 (converted to BGR by pylon's own converter) are
handled. ``trigger``: ``off`` free-runs, ``software`` triggers each frame from rcmcal,
``hardware`` waits for ``trigger_line`` (the robot controller fires it). Every frame keeps the
camera's timestamp (``camera_time_s``; ticks of 1 ns on USB3 cameras). The frames arrive
through :class:`~rcmcal.drivers.frames.BackgroundCapture` (a grab thread, a live camera).

pylon's camera emulation (``PYLON_CAMEMU=N``) serves CI: a ``pfs`` with ``ImageFilename`` and
``ImageFileMode On`` replays a folder of images through the real pylon runtime.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import Any

from rcmcal.plugin import (
    BackgroundCapture,
    CameraDeviceError,
    CameraDriverSpec,
    DriverOption,
    Frame,
    hookimpl,
    now_s,
)

PIXEL_FORMATS = ("Mono8", "BayerRG8", "RGB8")
TRIGGERS = ("off", "software", "hardware")
#: pylon's timestamp tick (1 ns on USB3 Vision cameras), s.
TICK_S = 1e-9

OPTIONS = (
    DriverOption("serial", "str", None, help="serial number (default: the only camera)"),
    DriverOption("pfs", "str", None, help="pylon feature file (.pfs) loaded on open"),
    DriverOption("exposure_us", "float", None, "us", "exposure time", minimum=1.0),
    DriverOption("gain_db", "float", None, "dB", "analog gain", minimum=0.0, maximum=48.0),
    DriverOption(
        "pixel_format", "str", None, help="Mono8, BayerRG8 or RGB8", choices=PIXEL_FORMATS
    ),
    DriverOption("trigger", "str", "off", help="off, software or hardware", choices=TRIGGERS),
    DriverOption("trigger_line", "str", "Line1", help="input line of the hardware trigger"),
    DriverOption("timeout_s", "float", 5.0, "s", "longest wait for one frame", minimum=0.01),
)


#: Largest pylon feature file read, bytes (pylon Viewer saves some 10-50 kB).
MAX_FEATURE_FILE_BYTES = 4 << 20


def _check_feature_file(pfs: str) -> None:
    """Refuse a feature file that is missing, not a regular file, too large, or holds no
    feature (an empty ``.pfs`` would leave the camera, or pylon's emulation serving its test
    pattern, as it is: recorded frames that are not the scene)."""
    from rcmcal.files import read_file_bytes

    if not Path(pfs).exists():
        raise CameraDeviceError(f"basler camera: feature file {pfs} not found")
    data = read_file_bytes(pfs, "basler camera: feature file", CameraDeviceError,
                           limit=MAX_FEATURE_FILE_BYTES)  # fmt: skip
    lines = [line.strip() for line in data.decode("latin-1").splitlines()]
    if not any(line and not line.startswith("#") for line in lines):
        raise CameraDeviceError(
            f"basler camera: feature file {pfs} holds no features (save one with pylon Viewer)"
        )


class BaslerCamera(BackgroundCapture):
    """One Basler camera (see the module docstring)."""

    def __init__(
        self,
        serial: str | None = None,
        pfs: str | None = None,
        exposure_us: float | None = None,
        gain_db: float | None = None,
        pixel_format: str | None = None,
        trigger: str = "off",
        trigger_line: str = "Line1",
        timeout_s: float = 5.0,
    ) -> None:
        if pfs is not None:
            _check_feature_file(pfs)
        self.serial, self.pfs = serial, pfs
        self.exposure_us, self.gain_db, self.pixel_format = exposure_us, gain_db, pixel_format
        self.trigger, self.trigger_line, self.timeout_s = trigger, trigger_line, timeout_s
        self._camera = None
        self._converter = None
        self._count = 0

    @property
    def label(self) -> str:
        return f"basler camera {self.serial}" if self.serial else "basler camera"

    # -- open and configure -------------------------------------------------------------

    def open(self) -> None:
        from pypylon import genicam, pylon

        try:
            device = _find_device(pylon, self.serial)
            camera = pylon.InstantCamera(pylon.TlFactory.GetInstance().CreateDevice(device))
            camera.Open()
            self.serial = device.GetSerialNumber()
            self._camera = camera
            self._configure(pylon)
        except genicam.GenericException as exc:
            self.close()
            raise CameraDeviceError(f"{self.label}: {_first_line(exc)}") from None
        self._converter = pylon.ImageFormatConverter()
        self._converter.OutputPixelFormat = pylon.PixelType_BGR8packed
        self._count = 0

    def _configure(self, pylon: ModuleType) -> None:
        camera = self._camera
        if self.pfs:
            pylon.FeaturePersistence.Load(self.pfs, camera.GetNodeMap(), True)
        if self.pixel_format:
            symbols = camera.PixelFormat.Symbolics
            wanted = (
                self.pixel_format if self.pixel_format in symbols else f"{self.pixel_format}Packed"
            )
            if wanted not in symbols:
                raise CameraDeviceError(
                    f"{self.label} does not offer pixel format {self.pixel_format}"
                )
            camera.PixelFormat.Value = wanted
        if self.exposure_us is not None:
            _set_first(camera, ("ExposureTime", "ExposureTimeAbs"), self.exposure_us)
        if self.gain_db is not None:
            _set_first(camera, ("Gain", "GainAbs"), self.gain_db)
        camera.TriggerSelector.Value = "FrameStart"
        if self.trigger == "off":
            camera.TriggerMode.Value = "Off"
        else:
            camera.TriggerMode.Value = "On"
            camera.TriggerSource.Value = (
                "Software" if self.trigger == "software" else self.trigger_line
            )

    def close(self) -> None:
        camera, self._camera = self._camera, None
        if camera is not None:
            if camera.IsGrabbing():
                camera.StopGrabbing()
            camera.Close()

    # -- frames ---------------------------------------------------------------------------

    def grab(self, count: int, timeout_s: float | None = None) -> list[Frame]:
        from pypylon import genicam, pylon

        if self._camera is None:
            self.open()
        timeout_ms = int(1000 * (timeout_s or self.timeout_s))
        camera = self._camera
        frames = []
        try:
            if not camera.IsGrabbing():
                camera.StartGrabbing(pylon.GrabStrategy_OneByOne)
            for _ in range(count):
                if self.trigger == "software":
                    camera.WaitForFrameTriggerReady(
                        timeout_ms, pylon.TimeoutHandling_ThrowException
                    )
                    camera.ExecuteSoftwareTrigger()
                result = camera.RetrieveResult(timeout_ms, pylon.TimeoutHandling_Return)
                frames.append(self._frame(result, timeout_ms))
        except genicam.TimeoutException:
            raise CameraDeviceError(
                f"{self.label}: no frame within {timeout_ms / 1e3:g} s"
            ) from None
        except genicam.GenericException as exc:
            raise CameraDeviceError(f"{self.label}: {_first_line(exc)}") from None
        return frames

    def _frame(self, result: Any, timeout_ms: int) -> Frame:
        """The frame of a pylon ``GrabResult`` (released here)."""
        if result is None or not result.IsValid():
            raise CameraDeviceError(f"{self.label}: no frame within {timeout_ms / 1e3:g} s")
        try:
            if not result.GrabSucceeded():
                raise CameraDeviceError(f"{self.label}: grab failed ({result.ErrorDescription})")
            mono = result.PixelType in _mono_types()
            image = result.Array.copy() if mono else self._converter.Convert(result).Array.copy()
            stamp = result.TimeStamp
        finally:
            result.Release()
        frame = Frame(image, self._count, now_s(), stamp * TICK_S if stamp else None)
        self._count += 1
        return frame


def _mono_types() -> set:
    from pypylon import pylon

    return {
        pylon.PixelType_Mono8,
        pylon.PixelType_Mono10,
        pylon.PixelType_Mono12,
        pylon.PixelType_Mono16,
    }


def _find_device(pylon: ModuleType, serial: str | None) -> Any:
    """The pylon ``DeviceInfo`` of the camera with ``serial`` (None: the only one)."""
    devices = list(pylon.TlFactory.GetInstance().EnumerateDevices())
    if not devices:
        raise CameraDeviceError(
            f"no Basler camera found{f' (serial {serial})' if serial else ''}; check the cable and "
            "that no other program holds it"
        )
    if serial is None:
        if len(devices) > 1:
            found = ", ".join(d.GetSerialNumber() for d in devices)
            raise CameraDeviceError(f"{len(devices)} Basler cameras found ({found}); give serial=")
        return devices[0]
    for device in devices:
        if device.GetSerialNumber() == serial:
            return device
    found = ", ".join(d.GetSerialNumber() for d in devices)
    raise CameraDeviceError(f"no Basler camera with serial {serial} (found: {found})")


def _set_first(camera: Any, names: tuple[str, ...], value: float) -> None:
    """Set the first of the features ``names`` the pylon ``InstantCamera`` has."""
    nodemap = camera.GetNodeMap()
    for name in names:
        node = nodemap.GetNode(name)
        if node is not None and hasattr(node, "SetValue"):
            try:
                node.SetValue(float(value))
            except Exception:
                node.SetValue(int(round(value)))
            return
    raise CameraDeviceError(f"camera has none of the features {', '.join(names)}")


def _first_line(exc: Exception) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


@hookimpl
def rcmcal_camera_drivers() -> list[CameraDriverSpec]:
    return [
        CameraDriverSpec(
            name="basler",
            description="Basler cameras through pypylon (pylon's emulation with PYLON_CAMEMU=N)",
            factory=BaslerCamera,
            options=OPTIONS,
            requires=("pypylon",),
            install_hint="pip install 'rcmcal[basler]'",
        )
    ]
