"""Hostile names and files shared by the scaffold and fuzz tests: each would run code, break a
literal or a line if it were pasted into Python source, TOML or a message."""

from __future__ import annotations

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
