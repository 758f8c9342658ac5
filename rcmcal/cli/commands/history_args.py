"""The history flags of the commands that record a run, and the one call that records it.

``--history PATH|URL`` (else ``RCMCAL_HISTORY``, else the per-user SQLite file),
``--no-history``, and the labels ``--robot-serial``, ``--instrument-id`` (``calibrate``,
``verify``), ``--tracker-serial`` (``pivot``), ``--camera-serial`` (``camera-calibrate``).

:func:`record_run` never costs the run: a store that cannot be opened or written gives one
warning line on stderr naming it (its password masked), and the command's exit code stays.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from rcmcal.history.location import ENVIRONMENT, StoreLocation, resolve_location

if TYPE_CHECKING:
    from rcmcal.history.record import RunRecord

LABELS = {
    "robot_serial": ("--robot-serial", "the robot's serial number, for the history"),
    "instrument_id": (
        "--instrument-id",
        "the instrument (needle, cannula lot, holder), for the history's charts per instrument",
    ),
    "tracker_serial": ("--tracker-serial", "the tracker's serial number, for the history"),
    "camera_serial": ("--camera-serial", "the camera's serial number, for the history"),
}
#: Longest reason shown in the warning line of a run not recorded.
REASON_CHARS = 300


def add_history_arguments(
    parser: argparse.ArgumentParser, labels: tuple[str, ...] = ("robot_serial", "instrument_id")
) -> None:
    group = parser.add_argument_group("history (docs/history.md)")
    group.add_argument(
        "--history",
        metavar="PATH|URL",
        help=f"record the run here: a SQLite file or a database URL (default: ${ENVIRONMENT}, "
        "else ~/.local/share/rcmcal/history.sqlite)",
    )
    group.add_argument("--no-history", action="store_true", help="record nothing")
    for name in labels:
        flag, text = LABELS[name]
        group.add_argument(flag, dest=name, metavar="ID", help=text)


def history_location(args: argparse.Namespace) -> StoreLocation | None:
    """The store named by the flags or the environment (checked before any work: a bad name
    is bad input, exit 2); None with ``--no-history``."""
    return resolve_location(args.history, args.no_history)


def command_argv(args: argparse.Namespace) -> list[str]:
    """The arguments the command was run with (``rcmcal`` itself left out)."""
    argv = getattr(args, "argv", None)
    return list(sys.argv[1:] if argv is None else argv)


def record_run(location: StoreLocation | None, record: RunRecord) -> dict[str, Any] | None:
    """Write ``record`` into the store: ``{store, run_id}``, or None when nothing was recorded
    (``--no-history``, or a store that failed: then one warning line on stderr)."""
    if location is None:
        return None
    try:
        from rcmcal.history.store import open_store

        with open_store(location) as store:
            run_id = store.add(record)
    except Exception as exc:  # noqa: BLE001 - a store that fails never costs the run
        print(
            f"rcmcal: warning: the run was not recorded in the history {location.shown}: "
            f"{location.mask(_reason(exc))}",
            file=sys.stderr,
        )
        return None
    return {"store": location.shown, "run_id": run_id}


def offline_provenance(
    args: argparse.Namespace,
    inputs: list[str],
    drivers: list[dict[str, Any]],
    seeds: dict[str, Any] | None = None,
    utc: str | None = None,
    mode: str = "hardware",
    **files: Any,
) -> dict[str, Any]:
    """The provenance of a command that reads recorded or given files (``pivot``,
    ``camera-calibrate``, ``evaluate``, ``update``, ``protocol``): mode ``hardware`` unless the
    recording says it is simulated (what it shows is a real device's, as far as rcmcal can
    know); ``files``: :func:`~rcmcal.history.provenance.checksums`' keywords; the other input
    files' checksums under ``checksums.inputs``."""
    from rcmcal.history.provenance import checksums, inputs_checksum, provenance

    sums = {**checksums(**files), "inputs": inputs_checksum(inputs)}
    return provenance(command_argv(args), mode, sums, drivers, seeds, utc)


def _reason(exc: BaseException) -> str:
    """One line saying why a store failed (a driver's message, without SQLAlchemy's SQL)."""
    if isinstance(exc, ModuleNotFoundError) and exc.name and "psycopg" in exc.name:
        return "PostgreSQL needs psycopg: pip install 'rcmcal[postgres]'"
    inner = getattr(exc, "orig", None) or exc
    text = str(inner).strip() or type(inner).__name__
    line = next((t.strip() for t in text.splitlines() if t.strip()), text)
    return line[:REASON_CHARS]


def rcm_results(
    final: Any, measurements: Any, software_values: Any, tolerance: Any
) -> dict[str, dict[str, Any]]:
    """The recorded RCM result of each plane: ``final`` (``{plane: PlaneResidual}``), with the
    error bars of the maneuver that measured it (the last of the plane commanded with
    ``software_values``, else the plane's last)."""
    from rcmcal.history.record import rcm_result

    results = {}
    for plane, error in final.items():
        mine = [m for m in measurements if m.plane == plane]
        same = [m for m in mine if m.software == software_values]
        details = (same or mine)[-1].evaluation if mine else {}
        results[plane] = rcm_result(
            error.position_error_mm,
            error.deviation_deg,
            details,
            tolerance.position_mm,
            tolerance.deviation_deg,
        )
    return results
