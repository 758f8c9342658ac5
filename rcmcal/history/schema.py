"""The history's tables (SQLAlchemy Core), as the newest migration leaves them.

- ``runs``: one row per recorded run: ``utc`` (ISO 8601, ``Z``), ``kind`` (``calibrate``,
  ``verify``, ``pivot``, ``camera-calibrate``), ``command`` (the command line, passwords
  masked), ``robot``, ``robot_serial``, ``instrument_id``, ``mode`` (``simulation``,
  ``rehearsal``, ``hardware``), ``verdict`` (``within``, ``out``, ``undecided`` or NULL),
  ``exit_code``, ``rcmcal_version`` and the whole ``provenance`` (JSON);
- ``results``: per run, one row per plane (RCM results: errors in mm and degrees, their
  uncertainty and its kind, the tolerance) or one row for a pivot's tool or a camera
  (``plane`` is then ``tool`` or ``camera``); ``quantities`` holds its other numbers (JSON);
- ``devices``: per run, the robot, each camera and the tracker: ``role`` (``robot``,
  ``camera:PLANE``, ``tracker``, ``camera``), ``driver``, ``label``, ``serial``.

A run and its rows are written in one transaction (:meth:`rcmcal.history.store.Store.add`).
:data:`HEAD` is the revision of the newest migration in ``migrations/versions``.
"""

from __future__ import annotations

from sqlalchemy import (
    JSON,
    Column,
    Float,
    ForeignKey,
    Integer,
    MetaData,
    String,
    Table,
    Text,
)

#: The schema revision this code reads and writes (the newest migration's).
HEAD = "0001"

metadata = MetaData()

runs = Table(
    "runs",
    metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    Column("utc", String(32), nullable=False, index=True),
    Column("kind", String(32), nullable=False),
    Column("command", Text, nullable=False),
    Column("robot", String(200), index=True),
    Column("robot_serial", String(200)),
    Column("instrument_id", String(200), index=True),
    Column("mode", String(16), nullable=False),
    Column("verdict", String(16)),
    Column("exit_code", Integer),
    Column("rcmcal_version", String(40), nullable=False),
    Column("provenance", JSON, nullable=False),
)

results = Table(
    "results",
    metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    Column(
        "run_id", Integer, ForeignKey("runs.id", ondelete="CASCADE"), nullable=False, index=True
    ),
    Column("plane", String(64)),
    Column("position_error_mm", Float),
    Column("deviation_deg", Float),
    Column("position_uncertainty_mm", Float),
    Column("deviation_uncertainty_deg", Float),
    Column("uncertainty_kind", String(32)),
    Column("tolerance_mm", Float),
    Column("tolerance_deg", Float),
    Column("quantities", JSON),
)

devices = Table(
    "devices",
    metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    Column(
        "run_id", Integer, ForeignKey("runs.id", ondelete="CASCADE"), nullable=False, index=True
    ),
    Column("role", String(64), nullable=False),
    Column("driver", String(200)),
    Column("label", String(400)),
    Column("serial", String(200)),
)
