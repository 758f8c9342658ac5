"""Hostile names and files shared by the scaffold and fuzz tests: each would run code, break a
literal or a line if it were pasted into Python source, TOML or a message."""

from __future__ import annotations

import os
import random
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARM_URDF = ROOT / "examples/rcmcal-example-arm/src/rcmcal_example_arm/urdf/example_arm.urdf"


def payload(marker: Path) -> str:
    """A Python statement that writes ``marker``: it must never run."""
    return f"open({str(marker)!r}, 'w').write('injected')"


def hostile_names(marker: Path) -> dict[str, str]:
    """Category -> a name of that category (each a link, joint or robot name)."""
    run = payload(marker)
    return {
        "newline-statement": f"base\n{run}\n#",
        "quotes": "tur\"ret's",
        "triple-quotes": "up\"\"\"per'''arm",
        "backslashes": "fore\\arm\\",
        "unicode": "wr\u00efst_\u65e5\u672c\u2028x\u0085y",
        "300-chars": "w" * 300,
        "format-braces": "fl}}{{ange{name}",
        "crlf-docstring": f'holder\r\n"""; {run}\n',
        "close-and-run": f"tip\n''')\n{run}\n#",
    }


#: the example arm's links, in chain order, and the category each is renamed to
LINKS = {
    "base_link": "newline-statement",
    "turret": "quotes",
    "upper_arm": "triple-quotes",
    "forearm": "backslashes",
    "wrist": "unicode",
    "wrist_2": "300-chars",
    "flange": "format-braces",
    "holder_link": "crlf-docstring",
    "needle_tip": "close-and-run",
}
JOINTS = {"waist": "newline-statement", "holder": "triple-quotes", "needle": "backslashes"}


def hostile_urdf(path: Path, marker: Path) -> Path:
    """The example arm with every link, three joints and the robot renamed hostilely."""
    names = hostile_names(marker)
    tree = ET.parse(ARM_URDF)
    root = tree.getroot()
    root.set("name", f"robot\n\"\"\"\n{payload(marker)}\n'''")
    for element in root.iter():
        if element.tag == "link" and element.get("name") in LINKS:
            element.set("name", names[LINKS[element.get("name")]])
        elif element.tag in ("parent", "child") and element.get("link") in LINKS:
            element.set("link", names[LINKS[element.get("link")]])
        elif element.tag == "joint" and element.get("name") in JOINTS:
            element.set("name", names[JOINTS[element.get("name")]] + "_j")
    tree.write(path, encoding="unicode")
    return path


# -- hostile files: devices, FIFOs, bombs, depth, binary (issue 24) ------------------------------


def alias_bomb(levels: int = 9) -> str:
    """A billion-laughs YAML document: under 1 kB, ``9**levels`` values once expanded."""
    names = "abcdefghijklmnop"[: levels + 1]
    lines = [f"{names[0]}: &{names[0]} [x, x, x, x, x, x, x, x, x]"]
    for parent, child in zip(names, names[1:]):
        lines.append(f"{child}: &{child} [" + ", ".join([f"*{parent}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def hostile_files(folder: Path) -> dict[str, Path]:
    """Category-labelled paths that are not documents: devices, a FIFO, a folder, a link to a
    device, a sparse 100 MB file, and binary contents (each made in ``folder``)."""
    folder.mkdir(parents=True, exist_ok=True)
    fifo = folder / "fifo.yaml"
    os.mkfifo(fifo)
    link = folder / "link.yaml"
    link.symlink_to("/dev/zero")
    sparse = folder / "sparse.yaml"
    with sparse.open("wb") as handle:
        handle.truncate(100 << 20)
    made = {"device /dev/zero": Path("/dev/zero"), "device /dev/urandom": Path("/dev/urandom")}
    made.update(
        {"fifo": fifo, "directory": folder, "link to /dev/zero": link, "sparse 100 MB": sparse}
    )
    for label, content in BINARY_CONTENTS.items():
        path = folder / f"{label.replace(' ', '-')}.yaml"
        path.write_bytes(content)
        made[f"binary: {label}"] = path
    return made


#: Binary contents no reader may decode (each must be one line).
BINARY_CONTENTS = {
    "random": bytes(random.Random(24).randrange(256) for _ in range(4096)),
    "nul bytes": b"name: a\x00\x00\n",
    "latin-1": "name: caf\xe9\n".encode("latin-1"),
    "png": b"\x89PNG\r\n\x1a\n" + b"\x00" * 64,
}
