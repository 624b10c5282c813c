#!/usr/bin/env python3
"""Print which top-level folder of pitch_sim_pkg imports which (grimp, the engine of import-linter).

    source setup.sh && python scripts/import_graph.py [--write]

``--write`` replaces the block between the markers of docs/ARCHITECTURE.md, stamped with the
commit (pitch_sim_pkg.provenance), so the page shows the graph of the code it was made from.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import grimp

from pitch_sim_pkg.provenance import provenance

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "ARCHITECTURE.md"
BEGIN, END = "<!-- import-graph:begin -->", "<!-- import-graph:end -->"
PACKAGE = "pitch_sim_pkg"


def folder(module: str) -> str:
    """pitch_sim_pkg.nodes.vehicle_node -> nodes; pitch_sim_pkg.output -> output."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def folder_graph() -> dict[str, set[str]]:
    graph = grimp.build_graph(PACKAGE, cache_dir=None)
    edges: dict[str, set[str]] = defaultdict(set)
    for importer in graph.modules:
        edges[folder(importer)]  # every folder and top-level module gets a row
        for imported in graph.find_modules_directly_imported_by(importer):
            a, b = folder(importer), folder(imported)
            if a != b and imported.startswith(PACKAGE + ".") and folder(imported) != PACKAGE:
                edges[a].add(b)
    return edges


def render() -> str:
    edges = folder_graph()
    width = max(len(k) for k in edges)
    rows = [f"{k:<{width}} -> {', '.join(sorted(v)) or '(nothing of the package)'}"
            for k, v in sorted(edges.items(), key=lambda kv: (-len(kv[1]), kv[0]))
            if k != PACKAGE]
    return (f"Direct imports between the folders, made by `scripts/import_graph.py --write` from "
            f"{provenance(ROOT).stamp()}:\n\n```\n" + "\n".join(rows) + "\n```")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="update docs/ARCHITECTURE.md")
    a = ap.parse_args()
    text = render()
    print(text)
    if a.write:
        doc = DOC.read_text(encoding="utf-8")
        head, _, rest = doc.partition(BEGIN)
        _, _, tail = rest.partition(END)
        DOC.write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
