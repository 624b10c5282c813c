"""Output of the command-line tools: rows (flat dicts) as table, JSON, CSV or Markdown.

Every tool prints a list of flat objects with the same keys in every format, so
``--format json`` output is the machine-readable twin of the aligned table.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from typing import Any, Iterable, Sequence

FORMATS = ("table", "json", "csv", "markdown")


class UsageError(Exception):
    """A bad command-line argument or input file: printed as one line, exit status 2."""


class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse whose errors are ONE line on stderr (no usage dump), exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)


def _cell(value: Any) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if value == 0.0:
            return "0"
        mag = abs(value)
        if 1e-3 <= mag < 1e6:
            return f"{value:.4g}" if mag < 1 else f"{value:.6g}"
        return f"{value:.4e}"
    if isinstance(value, bool):
        return "yes" if value else ""
    if value is None:
        return ""
    return str(value)


def _columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    cols: list[str] = []
    for row in rows:
        for key in row:
            if key not in cols:
                cols.append(key)
    return cols


def json_safe(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None (JSON has no NaN: null = n/a)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def render(rows: Sequence[dict[str, Any]], fmt: str = "table", title: str | None = None) -> str:
    """Render rows in one of FORMATS. ``title`` is shown above a table or Markdown only."""
    if fmt not in FORMATS:
        raise UsageError(f"--format {fmt!r} is not one of {', '.join(FORMATS)}")
    rows = list(rows)
    if fmt == "json":
        return json.dumps(json_safe(rows), indent=1)
    cols = _columns(rows)
    if fmt == "csv":
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
        writer.writeheader()
        for r in rows:
            writer.writerow({k: ("" if v is None else v) for k, v in r.items()})
        return buf.getvalue().rstrip("\n")
    cells = [[_cell(r.get(c)) for c in cols] for r in rows]
    if fmt == "markdown":
        lines = [f"**{title}**", ""] if title else []
        lines.append("| " + " | ".join(cols) + " |")
        lines.append("|" + "|".join("---" for _ in cols) + "|")
        lines += ["| " + " | ".join(row) + " |" for row in cells]
        return "\n".join(lines)
    widths = [max([len(c)] + [len(row[i]) for row in cells]) for i, c in enumerate(cols)]

    def line(values: Iterable[str]) -> str:
        out = []
        for i, v in enumerate(values):
            numeric = bool(cells) and all(_looks_numeric(row[i]) for row in cells)
            out.append(v.rjust(widths[i]) if numeric else v.ljust(widths[i]))
        return "  ".join(out).rstrip()

    lines = [title, ""] if title else []
    lines.append(line(cols))
    lines.append("  ".join("-" * w for w in widths))
    lines += [line(row) for row in cells]
    return "\n".join(lines)


def _looks_numeric(text: str) -> bool:
    if text in ("", "nan"):
        return True
    try:
        float(text)
    except ValueError:
        return False
    return True


def emit(rows: Sequence[dict[str, Any]], fmt: str = "table", title: str | None = None,
         stream=None) -> None:
    """Print rendered rows to ``stream`` (stdout by default)."""
    print(render(rows, fmt, title), file=stream or sys.stdout)
