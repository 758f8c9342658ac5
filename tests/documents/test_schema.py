"""The one schema layer: each kind of field, its bounds, and the three phrasings."""

from __future__ import annotations

import math

import pytest

from rcmcal.documents import EXPECTED, MUST, QUOTED, REQUIRED, At, Field, Schema
from rcmcal.errors import RcmcalError

AT = At("doc.yaml", RcmcalError)
SCHEMA = Schema(
    (
        Field("name", "text", nonempty=True),
        Field("size_mm", "number", "mm", low=1e-6, high=1e3, default=20.0),
        Field("gain", "number", low=1e-12, high=1.0, zero=True, magnitude=True, default=0.0),
        Field("count", "integer", low=1, high=10, default=None, null_is_absent=True),
        Field("flag", "boolean", default=False),
        Field("axis", "vector3", low=-10, high=10, default=(0.0, 0.0, 1.0)),
        Field("kind", "choice", choices=("normal", "uniform"), default="normal"),
        Field("items", "list", most=2, default=[]),
        Field("table", "mapping", default={}, means="(name: value)"),
    ),
    what="the document",
)


def refused(document: object, at: At = AT, schema: Schema = SCHEMA) -> str:
    with pytest.raises(RcmcalError) as info:
        schema.read(document, at)
    message = str(info.value)
    assert message.startswith(f"{at.source}: ") and "\n" not in message
    return message


def test_defaults_fill_what_is_absent_and_values_are_typed():
    values = SCHEMA.read({"name": "a", "size_mm": 3, "count": None, "axis": [1, 0, 0]}, AT)
    assert values == {"name": "a", "size_mm": 3.0, "gain": 0.0, "count": None, "flag": False,
                      "axis": (1.0, 0.0, 0.0), "kind": "normal", "items": [], "table": {}}  # fmt: skip
    assert type(values["size_mm"]) is float and type(values["axis"][0]) is float
    assert SCHEMA.field("name").default is REQUIRED


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ([1, 2], "doc.yaml: the document must be a mapping, got list"),
        ({}, "doc.yaml: name is missing"),
        ({"name": 3}, "name must be text, got 3"),
        ({"name": "  "}, "name must not be empty"),
        (
            {"name": "a", "nmae": 1},
            "unknown key nmae (known: name, size_mm, gain, count, flag, "
            "axis, kind, items, table); did you mean name?",
        ),
        ({"name": "a", "size_mm": True}, "size_mm must be a number, got True"),
        (
            {"name": "a", "size_mm": 5e-324},
            "size_mm must be a finite number > 0, within [1e-06, 1000] mm, got 5e-324",
        ),
        ({"name": "a", "size_mm": math.nan}, "must be a finite number > 0, within"),
        ({"name": "a", "size_mm": 10**400}, "got <an integer of about 400 digits>"),
        (
            {"name": "a", "gain": -2.0},
            "gain must be 0 or a finite number of magnitude within [1e-12, 1], got -2.0",
        ),
        ({"name": "a", "count": 11}, "count must be an integer within [1, 10], got 11"),
        ({"name": "a", "count": 2.0}, "count must be an integer, got 2.0"),
        ({"name": "a", "flag": "yes"}, "flag must be true or false, got 'yes'"),
        ({"name": "a", "axis": [1, 2]}, "axis must be a list of 3 numbers, got [1, 2]"),
        ({"name": "a", "axis": [1, 2, 30]}, "axis[2] must be a finite number within [-10, 10]"),
        ({"name": "a", "kind": "poisson"}, "kind must be normal or uniform, got 'poisson'"),
        ({"name": "a", "items": [1, 2, 3]}, "items must be a list of at most 2 entries, got 3"),
        ({"name": "a", "table": [1]}, "table must be a mapping (name: value), got list"),
        ({"name": "a", "table": {1: 2}}, "table: keys must be text, got 1"),
    ],
)
def test_each_refusal_is_one_line_naming_the_key(document, message):
    assert message in refused(document)


def test_a_zero_is_accepted_where_declared_and_a_negative_gain_within_bounds():
    values = SCHEMA.read({"name": "a", "gain": -0.5}, AT)
    assert values["gain"] == -0.5
    assert SCHEMA.read({"name": "a", "gain": 0}, AT)["gain"] == 0.0


def test_a_nested_mapping_names_its_path():
    inner = Schema((Field("driver", "text", hint="(see `rcmcal plugins`)"),))
    at = AT.child("cameras").child("xz")
    assert refused({}, at, inner) == "doc.yaml: cameras.xz.driver is missing (see `rcmcal plugins`)"
    assert "cameras.xz must be a mapping, got int" in refused(3, at, inner)


def test_other_keys_are_left_alone_where_a_schema_allows_them():
    open_schema = Schema((Field("a", "number"),), others=True)
    assert open_schema.read({"a": 1, "b": "anything"}, AT) == {"a": 1.0}


def test_the_protocol_phrasing():
    at = At("protocol p.yaml", RcmcalError, phrasing=EXPECTED)
    schema = Schema((Field("rcm_distance_mm", "number", positive=True, high=1e4),
                     Field("robot", "text", nonempty=True)))  # fmt: skip
    assert refused({"robot": "r"}, at, schema) == "protocol p.yaml: rcm_distance_mm: missing"
    assert refused({"rcm_distance_mm": True, "robot": "r"}, at, schema).endswith(
        "rcm_distance_mm: expected a number, got True")  # fmt: skip
    assert refused({"rcm_distance_mm": -1, "robot": "r"}, at, schema).endswith(
        "rcm_distance_mm: expected a finite number > 0, within (0, 10000], got -1")  # fmt: skip
    assert refused({"rcm_distance_mm": 1, "robot": ""}, at, schema).endswith(
        "robot: expected a non-empty string, got ''")  # fmt: skip


def test_the_robot_spec_phrasing():
    at = At("robot spec s.yaml", RcmcalError, phrasing=QUOTED)
    schema = Schema((Field("name", "text", nonempty=True), Field("tip_frame", default="tip")))
    assert refused({}, at, schema) == "robot spec s.yaml: missing required key 'name'"
    assert refused({"name": 3}, at, schema).endswith("'name' must be a non-empty string, got int 3")
    assert refused({"name": "a", "tip_fame": 1}, at, schema).endswith(
        "unknown key 'tip_fame' (did you mean 'tip_frame'?); known keys: name, tip_frame")  # fmt: skip


def test_an_unknown_kind_is_a_programming_error():
    with pytest.raises(ValueError, match="unknown kind"):
        Field("x", "float")


def test_a_default_mapping_or_list_is_a_fresh_copy_each_read():
    first = SCHEMA.read({"name": "a"}, AT)
    first["table"]["x"] = 1
    first["items"].append(1)
    again = SCHEMA.read({"name": "a"}, AT)
    assert again["table"] == {} and again["items"] == []


@pytest.mark.parametrize("phrasing", [MUST, EXPECTED, QUOTED], ids=["must", "expected", "quoted"])
def test_a_key_with_a_newline_is_named_on_one_line(phrasing):
    """A key that holds a newline (found by tests/analysis/test_fuzz_protocol.py: a parameter
    named ``'0\\n'`` under ``identifiability.observed_by``) is quoted, so the refusal stays one
    line."""
    at = At("fuzz.yaml", ValueError, "identifiability.observed_by.", phrasing)
    with pytest.raises(ValueError) as caught:
        at.wrong("0\n", "a list", None)
    message = str(caught.value)
    assert "\n" not in message and "\\n" in message and message.startswith("fuzz.yaml: ")
    assert at.name("plain") == phrasing.name("identifiability.observed_by.plain")
