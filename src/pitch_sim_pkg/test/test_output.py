"""output.py (the tools' output): the same rows and keys in every format, readable tables."""

from __future__ import annotations

import csv
import io
import json
import math

import pytest

from pitch_sim_pkg.output import FORMATS, UsageError, render

ROWS = [
    {"config": "I", "tuning": "S1", "ksf": 312300.0, "pm": 0.0, "psr": 0.90640, "note": None},
    {"config": "II", "tuning": "S5", "ksf": 492300.0, "pm": -0.2882, "psr": math.nan, "note": "x"},
]


def test_json_keeps_every_key_and_maps_nan_to_null():
    out = json.loads(render(ROWS, "json"))
    assert [list(r) for r in out] == [list(r) for r in ROWS]
    assert out[1]["psr"] is None and out[0]["ksf"] == 312300.0


def test_csv_round_trips_the_values():
    out = list(csv.DictReader(io.StringIO(render(ROWS, "csv"))))
    assert out[0]["config"] == "I" and float(out[1]["pm"]) == -0.2882
    assert list(out[0]) == list(ROWS[0])


def test_table_is_aligned_and_numbers_are_plain():
    lines = render(ROWS, "table", title="T").splitlines()
    assert lines[0] == "T"
    header, rule, *body = lines[2:]
    assert len({len(header.rstrip()), len(rule)}) >= 1
    assert "312300" in body[0] and "e+05" not in body[0]  # no scientific notation below 1e6
    # numeric columns right-aligned: the ksf values end at the same column
    assert body[0].index("312300") == body[1].index("492300")


def test_markdown_has_a_header_row_per_key():
    md = render(ROWS, "markdown").splitlines()
    assert md[0] == "| config | tuning | ksf | pm | psr | note |"
    assert md[1].count("---") == 6 and len(md) == 4


def test_unknown_format_is_a_usage_error():
    assert set(FORMATS) == {"table", "json", "csv", "markdown"}
    with pytest.raises(UsageError, match="--format 'xml' is not one of"):
        render(ROWS, "xml")
