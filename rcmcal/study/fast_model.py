"""The fast measurement model: exact geometry plus a per-plane noise and bias.

Instead of rendering frames, segmenting them and estimating the RCM, the fast model runs the
estimator on the exact needle geometry of the physical robot executing the commanded maneuver
(:class:`rcmcal.calibration.GeometricMeasurement`) and adds, per plane and quantity::

    measured = exact + gain * exact + bias + u + e,
        u ~ N(0, sample_sigma^2) once per calibration,  e ~ N(0, sigma^2) per maneuver

The image pipeline's error is mostly a function of the needle's pose in the pixels, so it
persists over the maneuvers of one calibration (``u``) and only partly varies between them
(``e``). The constants were fitted from rendered calibrations (``rcmcal study-fit-model``;
:data:`DEFAULT_MODEL_FILE` is fitted for the default camera, 4024 x 3036 px at 0.016 mm/px).

Units: mm and degrees.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.documents import At, Field, Schema, parse_yaml, read_yaml_file
from rcmcal.errors import RcmcalError

DEFAULT_MODEL_FILE = "fast_model_default.yaml"
#: Largest fast-model file read, bytes.
MODEL_FILE_BYTES = 1 << 20
#: Plausible magnitudes besides 0: biases and sigmas (mm or deg), gains (a fraction), and the
#: RCM distance (mm). Beyond them, a typo or a hostile file.
SIZE_RANGE = (1e-12, 100.0)
GAIN_RANGE = (1e-12, 1.0, "(a fraction)")
RCM_DISTANCE_RANGE = (1e-3, 1000.0, "mm")


def _noise_field(key: str) -> Field:
    """A gain (a fraction, either sign), a bias (mm or deg, either sign) or a sigma (>= 0)."""
    low, high, unit = (
        GAIN_RANGE
        if key.endswith("_gain")
        else (*SIZE_RANGE, "mm" if key.endswith("_mm") else "deg")
    )
    signed = "sigma" not in key
    return Field(key, "number", unit, low, high, zero=True, magnitude=signed, default=0.0)


#: One plane's noise (every key defaults to 0).
NOISE = Schema(
    tuple(
        _noise_field(key)
        for key in (
            "position_gain",
            "deviation_gain",
            "position_bias_mm",
            "position_sigma_mm",
            "position_sample_sigma_mm",
            "deviation_bias_deg",
            "deviation_sigma_deg",
            "deviation_sample_sigma_deg",
        )
    )
)
FIELDS = NOISE.keys
#: The fast-model file: per plane noise, and what it was fitted for.
SCHEMA = Schema(
    (
        Field("format_version", "integer", low=1, high=1, default=1),
        Field("camera", "mapping", default={}),
        Field("planes", "mapping", means="(plane: noise)"),
        Field("default", default=None),
        Field("fit", "mapping", default={}),
        Field("rcm_distance_mm", "number", "mm", *RCM_DISTANCE_RANGE[:2], default=20.0),
    ),
    what="a fast-model file",
)


@dataclass(frozen=True)
class PlaneNoise:
    """Measured minus true, in one plane: bias (mean), sigma (standard deviation between the
    maneuvers of one calibration), sample_sigma (of the per-calibration offset) and gain (the
    error per unit of the exact value: the pipeline's scale error, dimensionless)."""

    position_gain: float = 0.0
    deviation_gain: float = 0.0

    position_bias_mm: float = 0.0
    position_sigma_mm: float = 0.0
    position_sample_sigma_mm: float = 0.0
    deviation_bias_deg: float = 0.0
    deviation_sigma_deg: float = 0.0
    deviation_sample_sigma_deg: float = 0.0


@dataclass(frozen=True)
class FastModel:
    """Noise per plane name; ``default`` serves planes the fit did not name.

    Attributes:
        camera: the camera the constants were fitted for (width, height px; pixel_size_mm).
        planes: plane name -> noise.
        default: the noise of any other plane (the mean of the fitted planes).
        fit: how the constants were obtained (samples, robot, command), for the record.
    """

    camera: dict[str, float]
    planes: dict[str, PlaneNoise]
    default: PlaneNoise
    fit: dict[str, Any]
    #: the RCM distance the position gain refers to (the exact position error is the RCM
    #: distance from the tip minus this, mm)
    rcm_distance_mm: float = 20.0

    def noise(self, plane: str) -> PlaneNoise:
        return self.planes.get(plane, self.default)

    def sample_offsets(self, plane: str, rng: np.random.Generator) -> tuple[float, float]:
        """One calibration's persistent offset in ``plane``: bias + u (mm, deg)."""
        n = self.noise(plane)
        z = rng.standard_normal(2)
        return (
            n.position_bias_mm + n.position_sample_sigma_mm * float(z[0]),
            n.deviation_bias_deg + n.deviation_sample_sigma_deg * float(z[1]),
        )

    def measure(
        self,
        plane: str,
        true_position_mm: float,
        true_deviation_deg: float,
        rng: np.random.Generator,
        offsets: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[float, float]:
        """One noisy measurement (mm, deg) of a maneuver whose exact estimate is given, with
        the calibration's ``offsets`` (:meth:`sample_offsets`: the bias is part of them)."""
        n = self.noise(plane)
        z = rng.standard_normal(2)
        exact_position_mm = true_position_mm - self.rcm_distance_mm
        return (
            true_position_mm
            + n.position_gain * exact_position_mm
            + offsets[0]
            + n.position_sigma_mm * float(z[0]),
            true_deviation_deg * (1.0 + n.deviation_gain)
            + offsets[1]
            + n.deviation_sigma_deg * float(z[1]),
        )

    def to_document(self) -> dict[str, Any]:
        return {
            "format_version": 1,
            "camera": dict(self.camera),
            "planes": {p: asdict(n) for p, n in self.planes.items()},
            "default": asdict(self.default),
            "fit": dict(self.fit),
            "rcm_distance_mm": self.rcm_distance_mm,
        }


def from_document(doc: Any, source: str = "fast model") -> FastModel:
    """The :class:`FastModel` of a parsed fast-model document (:data:`SCHEMA`)."""
    at = At(source, RcmcalError)
    values = SCHEMA.read(doc, at)
    planes = {
        plane: PlaneNoise(**NOISE.read(noise, at.child(f"planes.{plane}")))
        for plane, noise in values["planes"].items()
    }
    if values["default"] is not None:
        default = PlaneNoise(**NOISE.read(values["default"], at.child("default")))
    else:
        default = mean_noise(list(planes.values()))
    return FastModel(
        dict(values["camera"]), planes, default, dict(values["fit"]), values["rcm_distance_mm"]
    )


def mean_noise(noises: list[PlaneNoise]) -> PlaneNoise:
    if not noises:
        return PlaneNoise()
    return PlaneNoise(**{f: float(np.mean([getattr(n, f) for n in noises])) for f in FIELDS})


def load_fast_model(path: str | Path | None = None) -> FastModel:
    """The fitted constants in ``path``, or the shipped ones of the default camera."""
    if path is None:
        text = resources.files("rcmcal.study").joinpath(DEFAULT_MODEL_FILE).read_text()
        return from_document(parse_yaml(text, DEFAULT_MODEL_FILE, RcmcalError), DEFAULT_MODEL_FILE)
    document = read_yaml_file(path, "fast-model file", RcmcalError, limit=MODEL_FILE_BYTES)
    return from_document(document, str(path))
