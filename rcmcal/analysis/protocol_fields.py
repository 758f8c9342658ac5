"""The protocol document's fields, declared once (:mod:`rcmcal.documents` schemas, one per
mapping): what :func:`rcmcal.analysis.protocol_io.parse_protocol` checks. Units: mm and
degrees, as in the file. Keys beyond these (which later versions add) are left alone.
"""

from __future__ import annotations

import math

from rcmcal.analysis.analyzer import CLASSES
from rcmcal.documents import Field, Schema

#: Ranges of the maneuver settings a protocol may hold (beyond them: a typo or a hostile file).
MAX_REPETITIONS = 20
SAMPLES_PER_CYCLE = (8, 2000)
MAX_AMPLITUDE_DEG = 60.0
MAX_LENGTH_MM = 10_000.0
MAX_DOF = 100
MAX_PARAMETERS = 10_000
MAX_ABS_VALUE = 1e9  #: gains, sensitivities, nominal values, effects
MAX_STRING = 1000  #: characters of a name
#: Largest protocol file read, bytes (a protocol is some 30 kB).
PROTOCOL_FILE_BYTES = 8 << 20

_AT_MOST = {"low": -MAX_ABS_VALUE, "high": MAX_ABS_VALUE}  #: a gain, nominal, effect, sensitivity
_NAME = {"kind": "text", "nonempty": True, "most": MAX_STRING}
_UNIT = Field("unit", "choice", choices=("mm", "deg"))
#: The top level; other keys (which later versions add) are left alone.
TOP = Schema(
    (
        Field("robot", **_NAME),
        Field("urdf", "text", default="", most=10_000),
        Field("urdf_checksum", **_NAME),
        Field("dof", "integer", low=1, high=MAX_DOF),
        Field("tip_frame", **_NAME),
        Field("tip_frame_reason", "text", default="", most=10_000),
        Field("needle_axis", "vector3", default=(0.0, 0.0, 1.0), **_AT_MOST),
        Field("home", "list", default=[], most=MAX_DOF),
        Field("rcm_distance_mm", "number", positive=True, high=MAX_LENGTH_MM),
        Field("needle_length_mm", "number", positive=True, high=MAX_LENGTH_MM),
        Field("amplitude_deg", "number", positive=True, high=MAX_AMPLITUDE_DEG),
        Field("repetitions", "integer", low=1, high=MAX_REPETITIONS, default=None),
        Field(
            "samples_per_cycle",
            "integer",
            low=SAMPLES_PER_CYCLE[0],
            high=SAMPLES_PER_CYCLE[1],
            default=None,
        ),  # fmt: skip
        Field("delta_mm", "number", positive=True, high=MAX_LENGTH_MM, default=None),
        Field("delta_deg", "number", positive=True, high=180.0, default=None),
        Field("thresholds", "mapping", default={}),
        Field("planes", "list", most=100),
        Field("parameters", "list", most=MAX_PARAMETERS),
        Field("coupled", "list", default=[], most=MAX_PARAMETERS),
        Field("identifiability", "mapping"),
        Field("steps", "list", most=2),
        Field("tolerance", "mapping"),
        Field("sensitivity", "mapping"),
        Field("warnings", "list", default=[], most=MAX_PARAMETERS),
    ),
    others=True,
)
THRESHOLDS = Schema(
    (
        Field("position_mm", "number", positive=True, high=MAX_ABS_VALUE, default=None),
        Field("deviation_deg", "number", positive=True, high=MAX_ABS_VALUE, default=None),
    ),
    others=True,
)
PLANE = Schema((Field("name", **_NAME), Field("normal", "vector3", **_AT_MOST)), others=True)
EFFECT = Schema(
    (
        Field("position_mm", "number", **_AT_MOST),
        Field("deviation_deg", "number", **_AT_MOST),
        Field("class", "choice", choices=CLASSES),
    ),
    others=True,
)
PARAMETER = Schema(
    (
        Field("name", **_NAME),
        Field("urdf_parameter", **_NAME),
        Field("joint", default=None, **_NAME),
        Field("component", default=None, **_NAME),
        _UNIT,
        Field("nominal", "number", default=0.0, **_AT_MOST),
        Field("instrument", "boolean"),
        Field("effects", "mapping"),
    ),
    others=True,
)
HOME = Schema(
    (Field("joint", **_NAME), Field("value", "number", low=-1e5, high=1e5), _UNIT), others=True
)
STEP = Schema(
    (
        Field("plane"),
        Field("position", "list", default=[], most=MAX_PARAMETERS),
        Field("deviation", "list", default=[], most=MAX_PARAMETERS),
        Field("gains", "mapping", default={}),
    ),
    others=True,
)
IDENTIFIABILITY = Schema(
    (
        Field("parameters", "list", default=[], most=MAX_PARAMETERS),
        Field("rank", "integer", low=0, high=MAX_PARAMETERS, default=0),
        Field("singular_values", "list", default=[], most=MAX_PARAMETERS),
        Field(
            "condition_number", "number", low=0.0, high=math.inf, default=None, null_is_absent=True
        ),  # fmt: skip
        Field("identifiable", "list", most=MAX_PARAMETERS),
        Field("not_identifiable", "list", default=[], most=MAX_PARAMETERS),
        Field("observed_by", "mapping", default={}),
    ),
    others=True,
)
TOLERANCE = Schema(
    (
        Field("position_mm", "number", positive=True, high=1e3),
        Field("deviation_deg", "number", positive=True, high=180.0),
    ),
    others=True,
)
SENSITIVITY = Schema(
    (
        Field("rows", "list", most=4),
        Field("parameters", "list", most=MAX_PARAMETERS),
        Field("matrix", "list", most=4),
    ),
    others=True,
)
#: One number of a list or table (a gain, a singular value, a sensitivity), and one name.
VALUE = Field("value", "number", **_AT_MOST)
WORD = Field("value", **_NAME)
