"""rcmcal's documents: YAML and JSON parsed safely (:mod:`.parse`) and the one declarative
schema of their fields (:mod:`.schema`). Files themselves are read and written by
:mod:`rcmcal.files`; this package imports only it, :mod:`rcmcal.errors`, the standard library,
numpy and PyYAML."""

from rcmcal.documents.parse import (
    MAX_DEPTH,
    MAX_NODES,
    QUOTE_CHARS,
    finite_or_none,
    out_of_range,
    parse_json,
    parse_yaml,
    quote,
    read_json_file,
    read_yaml_file,
    to_json_text,
    yaml_loader,
)
from rcmcal.documents.schema import (
    REQUIRED,
    At,
    Field,
    FieldReader,
    Schema,
    is_number,
    kind_of,
    mapping,
)

__all__ = [
    "MAX_DEPTH",
    "MAX_NODES",
    "QUOTE_CHARS",
    "REQUIRED",
    "At",
    "Field",
    "FieldReader",
    "Schema",
    "finite_or_none",
    "is_number",
    "kind_of",
    "mapping",
    "out_of_range",
    "parse_json",
    "parse_yaml",
    "quote",
    "read_json_file",
    "read_yaml_file",
    "to_json_text",
    "yaml_loader",
]
