"""Where a result came from: ``provenance`` in every JSON document, the calibrated URDF's header
comment and the report.

``provenance = {rcmcal_version, utc, command, checksums: {description, protocol, cameras,
tool}, drivers: [{role, driver, label, serial}], seeds, mode}``:

- ``utc``: when the run started, ISO 8601 to the second with ``Z``;
- ``command``: the command line as typed (``rcmcal calibrate ...``), a URL's password masked;
- ``checksums``: ``{path, sha256}`` of each input file (``cameras`` by plane), None when absent;
- ``drivers``: the robot, each camera and the tracker; ``serial`` where a driver or a flag knows
  it (``--robot-serial``; a driver's ``serial`` attribute or option);
- ``seeds``: the seeds that drew the run (``assembly_seed``, ``noise_seed``, a RANSAC ``seed``);
- ``mode``: ``simulation`` (a simulated robot), ``rehearsal`` (a dry run) or ``hardware``.

An XML comment may not hold ``--``: the URDF's comment carries the same document as one JSON
line in which each ``-`` of a ``--`` is written ``\\u002d`` (still JSON; :func:`from_urdf`
reads it back).
"""

from __future__ import annotations

import hashlib
import json
import re
import shlex
from collections.abc import Iterable, Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from rcmcal import __version__
from rcmcal.history.location import mask_secrets

MODES = ("simulation", "rehearsal", "hardware")
#: How each mode reads in a title.
MODE_WORDS = {
    "simulation": "simulation",
    "rehearsal": "rehearsal (dry run)",
    "hardware": "hardware",
}
#: The first word of the URDF comment rcmcal writes (an older one is replaced, not kept).
URDF_MARK = " rcmcal provenance:"
#: Largest file hashed, bytes (a description or a camera file is far smaller).
MAX_HASHED_BYTES = 1 << 30


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second, ``Z`` suffix."""
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def command_line(argv: Sequence[str]) -> str:
    """``rcmcal ARGV...`` as a shell would take it, every URL's password masked."""
    return mask_secrets(shlex.join(["rcmcal", *map(str, argv)]))


def file_checksum(path: str | Path | None) -> dict[str, str] | None:
    """``{path, sha256}`` of a file; None when ``path`` is None or names no regular file."""
    if path is None:
        return None
    p = Path(path)
    if not p.is_file():
        return None
    digest = hashlib.sha256()
    read = 0
    with p.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            read += len(block)
            if read > MAX_HASHED_BYTES:
                return {"path": str(path), "sha256": None}
            digest.update(block)
    return {"path": str(path), "sha256": digest.hexdigest()}


def checksums(
    description: str | Path | None = None,
    protocol: str | Path | None = None,
    cameras: Mapping[str, str | Path | None] | None = None,
    tool: str | Path | None = None,
) -> dict[str, Any]:
    """The checksums of a run's input files (see the module docstring)."""
    return {
        "description": file_checksum(description),
        "protocol": file_checksum(protocol),
        "cameras": {plane: file_checksum(path) for plane, path in (cameras or {}).items()},
        "tool": file_checksum(tool),
    }


def device(role: str, driver: str | None, label: str = "", serial: Any = None) -> dict[str, Any]:
    """One entry of ``drivers``: a device's role, its driver, label and serial (or None)."""
    return {
        "role": role,
        "driver": driver,
        "label": label or driver,
        "serial": None if serial in (None, "") else str(serial),
    }


def provenance(
    argv: Sequence[str],
    mode: str,
    files: Mapping[str, Any] | None = None,
    drivers: Iterable[Mapping[str, Any]] = (),
    seeds: Mapping[str, Any] | None = None,
    utc: str | None = None,
) -> dict[str, Any]:
    """The provenance document of one run (see the module docstring)."""
    if mode not in MODES:
        raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
    return {
        "rcmcal_version": __version__,
        "utc": utc or utc_now(),
        "command": command_line(argv),
        "checksums": dict(files) if files is not None else checksums(),
        "drivers": [dict(d) for d in drivers],
        "seeds": {k: v for k, v in (seeds or {}).items() if v is not None},
        "mode": mode,
    }


def headline(prov: Mapping[str, Any]) -> str:
    """One line for people: version, date, mode (a simulation says it is not a real robot's)."""
    text = f"rcmcal {prov['rcmcal_version']}, {prov['utc']}, {prov['mode'].upper()}"
    if prov["mode"] == "simulation":
        text += ": a simulated robot, not a calibration of a real one"
    elif prov["mode"] == "rehearsal":
        text += ": a dry run, not a calibration of the real robot"
    return text


def urdf_comment(prov: Mapping[str, Any]) -> str:
    """The body of the URDF's provenance comment (no ``--`` in it; see the docstring)."""
    data = json.dumps(prov, sort_keys=True, ensure_ascii=True).replace("--", "-\\u002d")
    while "--" in data:  # "---": escape what the first pass joined
        data = data.replace("--", "-\\u002d")
    sums = prov.get("checksums", {})
    lines = [f"{URDF_MARK} {headline(prov)}"]
    for key in ("description", "protocol", "tool"):
        entry = sums.get(key)
        if entry:
            lines.append(f"  {key} sha256 {entry['sha256']} ({_no_dashes(entry['path'])})")
    for plane, entry in (sums.get("cameras") or {}).items():
        if entry:
            lines.append(f"  camera {plane} sha256 {entry['sha256']} ({_no_dashes(entry['path'])})")
    lines.append(f"  {data}")
    return "\n".join(lines) + "\n"


def _no_dashes(text: str) -> str:
    return re.sub(r"-(?=-)", "-\u200b", text)  # a path with "--" stays readable, comment-safe


def mark_urdf(urdf_text: str, prov: Mapping[str, Any]) -> str:
    """``urdf_text`` with its provenance comment after the XML declaration; an earlier rcmcal
    provenance comment (a calibration of a calibrated URDF) is dropped, others are kept."""
    head, robot, rest = urdf_text.partition("<robot")
    head = re.sub(r"<!--" + re.escape(URDF_MARK) + r".*?-->\n?", "", head, flags=re.S)
    urdf_text = head + robot + rest
    comment = f"<!--{urdf_comment(prov)}-->\n"
    decl, sep, body = urdf_text.partition("?>\n")
    if sep and decl.startswith("<?xml"):
        return decl + sep + comment + body
    return comment + urdf_text


def from_urdf(urdf_text: str) -> dict[str, Any] | None:
    """The provenance document in a URDF written by rcmcal; None when there is none."""
    head = urdf_text.split("<robot", 1)[0]
    found = re.search(r"<!--" + re.escape(URDF_MARK) + r"(.*?)-->", head, re.S)
    if not found:
        return None
    last = found.group(1).strip().splitlines()[-1].strip()
    try:
        return json.loads(last)
    except ValueError:
        return None


def inputs_checksum(paths: Iterable[str | Path]) -> list[dict[str, Any]]:
    """``{path, sha256}`` of each input (a folder: of its files' names and contents, sorted)."""
    found = []
    for path in paths:
        p = Path(path)
        if p.is_dir():
            digest = hashlib.sha256()
            for child in sorted(c for c in p.rglob("*") if c.is_file()):
                entry = file_checksum(child)
                digest.update(f"{child.relative_to(p)}\0{entry and entry['sha256']}\n".encode())
            found.append({"path": str(path), "sha256": digest.hexdigest()})
        else:
            found.append(file_checksum(p) or {"path": str(path), "sha256": None})
    return found
