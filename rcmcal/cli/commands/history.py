"""``rcmcal history``: the recorded runs, newest first; ``--json``, ``--html PAGE``.

``--robot R`` (a name or a serial), ``--instrument I``, ``--since DATE`` (``2026-01-31`` or an
ISO 8601 time; without a zone, UTC) filter the runs. The store is ``--history PATH|URL``, else
``RCMCAL_HISTORY``, else the per-user SQLite file (docs/history.md).
"""

from __future__ import annotations

import argparse
import sys
from datetime import datetime, timezone
from typing import Any

from rcmcal.cli.output import print_json
from rcmcal.files import check_outputs


def register(sub: argparse._SubParsersAction) -> None:
    sub.add_parser(
        "history",
        help="the recorded calibrations and verifications, with drift charts",
        description="List the recorded runs (calibrate, verify, pivot, camera-calibrate), "
        "newest first; --html writes per-plane control charts of each robot's RCM error and "
        "deviation, with the tolerance and a drift warning.",
        configure=_arguments,
    )


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", metavar="R", help="only this robot (name or serial)")
    parser.add_argument("--instrument", metavar="I", help="only this --instrument-id")
    parser.add_argument(
        "--since", metavar="DATE", type=since_utc, help="only runs at or after DATE (UTC)"
    )
    parser.add_argument(
        "--history",
        metavar="PATH|URL",
        help="the store (default: $RCMCAL_HISTORY, else ~/.local/share/rcmcal/history.sqlite)",
    )
    parser.add_argument("--html", metavar="PAGE.html", help="write the control charts' page")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.set_defaults(func=run_history)


def since_utc(text: str) -> str:
    """``--since``: a date or ISO 8601 time as the store's UTC text (``...T...Z``)."""
    try:
        moment = datetime.fromisoformat(text.strip().replace("Z", "+00:00").replace("z", "+00:00"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a date (2026-01-31) or an ISO 8601 time (2026-01-31T08:00Z)"
        ) from None
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=timezone.utc)
    return moment.astimezone(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def run_history(args: argparse.Namespace) -> int:
    from rcmcal.history.location import resolve_location
    from rcmcal.history.reading import read_runs
    from rcmcal.history.summary import summary

    location = resolve_location(args.history)
    assert location is not None
    if args.html:
        from rcmcal.cli.preflight import check_writable

        check_outputs([args.html])
        check_writable([("--html", args.html)])
    runs = read_runs(location, args.robot, args.instrument, args.since)
    filters = _filters(args)
    if args.html:
        from rcmcal.history.page import write_page

        write_page(args.html, runs, location.shown, filters)
    if args.json:
        print_json({"runs": runs, "store": location.shown, "summary": summary(runs)})
        return 0
    _print_runs(runs, location.shown, filters, summary(runs))
    if args.html:
        print(f"page: {args.html}")
    return 0


def _filters(args: argparse.Namespace) -> str:
    given = [("robot", args.robot), ("instrument", args.instrument), ("since", args.since)]
    shown = [f"{k} {v}" for k, v in given if v]
    return f" ({', '.join(shown)})" if shown else ""


def _print_runs(runs: list[dict], store: str, filters: str, info: dict[str, Any]) -> None:
    from rcmcal.cli.commands.common import print_table

    print(f"history {store}{filters}: {len(runs)} run{'s' if len(runs) != 1 else ''}")
    if runs:
        rows = []
        for r in runs:
            planes = ", ".join(
                f"{p} {v['position_error_mm']:+.3f} mm {v['deviation_deg']:+.3f} deg"
                for p, v in r["results"].items()
                if v.get("position_error_mm") is not None
            )
            rows.append(
                [
                    r["id"],
                    r["utc"],
                    r["kind"],
                    r["robot"] or "-",
                    r["instrument_id"] or "-",
                    r["mode"],
                    r["verdict"] or "-",
                    planes or "-",
                ]  # fmt: skip
            )
        print()
        print_table(
            ["id", "UTC", "kind", "robot", "instrument", "mode", "verdict", "results"], rows
        )
    for robot, entry in info["robots"].items():
        days = entry["days_since_calibration"]
        when = f"{days:.1f} days since its last calibration" if days is not None else "no "
        when = when if days is not None else "no calibration within tolerance recorded"
        print(f"\n{robot}: {when}")
        for text in entry["warnings"]:
            print(f"warning: {text}", file=sys.stderr)
