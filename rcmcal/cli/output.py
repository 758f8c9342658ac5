"""What a command prints on stdout: exactly one JSON document (files: :mod:`rcmcal.files`)."""

from __future__ import annotations

import sys
from typing import Any

from rcmcal.documents import to_json_text


def print_json(document: Any) -> None:
    """Print exactly one JSON document on stdout (strict: non-finite numbers as null)."""
    sys.stdout.write(to_json_text(document))
