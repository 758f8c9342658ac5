"""The calibration record: every ``calibrate``, ``verify``, ``pivot`` and ``camera-calibrate``
run, with its results, their uncertainty and verdict, and its provenance.

- :mod:`~rcmcal.history.location`: which store (``--history PATH|URL``, ``RCMCAL_HISTORY``,
  else SQLite at the per-user path), and its name with any password masked;
- :mod:`~rcmcal.history.provenance`: where a result came from (version, UTC date, command
  line, checksums, drivers and devices, seeds, mode), for the JSON, the URDF and the report;
- :mod:`~rcmcal.history.record`: one run as a :class:`~rcmcal.history.record.RunRecord`;
- :mod:`~rcmcal.history.store`: the database (SQLAlchemy 2; its schema migrated by Alembic,
  the scripts shipped in ``migrations/``), one transaction per run;
- :mod:`~rcmcal.history.charts` and :mod:`~rcmcal.history.page`: control charts and the page.

SQLAlchemy and Alembic are imported only when a run is recorded or read, never at start-up.
"""
