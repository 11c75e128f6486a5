"""The benchmark tables in docs/, made again from the benchmarks' JSON in the tree.

    python benchmarks/render_docs.py           # rewrite every table listed in TABLES
    python benchmarks/render_docs.py --check   # exit 1, naming the file, where one differs

Each benchmark writes its figures as JSON and renders its markdown table from that JSON alone
(its ``markdown`` function); this script calls the same renderer, so a table in docs/ that
was edited by hand, or left behind by a newer JSON, is found (``./test.sh`` runs ``--check``).
``benchmarks/run_all.sh`` runs the benchmarks first.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

#: (benchmark module, its JSON, its table, how the benchmark writes the table from the JSON)
TABLES: list[tuple[str, str, str, Callable[[Any, Any], str]]] = [
    ("bench_actuator", "actuator_benchmark.json", "actuator_benchmark.md",
     lambda m, d: m.markdown(d) + "\n"),
    ("bench_campaign", "campaign_benchmark.json", "campaign_benchmark.md",
     lambda m, d: m.markdown(d)),
    ("bench_identify", "identification_benchmark.json", "identification_benchmark.md",
     lambda m, d: m.markdown(d)),
    ("bench_visitors", "visitors_benchmark.json", "visitors_benchmark.md",
     lambda m, d: m.markdown(d)),
    ("cut_out_map", "campaign_cut_out.json", "campaign_cut_out.md", lambda m, d: m.markdown(d)),
    ("fault_matrix", "fault_matrix.json", "fault_matrix.md", lambda m, d: m.markdown(d)),
    ("soak", "soak_benchmark.json", "soak_benchmark.md", lambda m, d: m.markdown(d)),
]  # fmt: skip


def render(module: str, js: str, fn: Callable[[Any, Any], str]) -> str:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    mod = importlib.import_module(module)
    return fn(mod, json.loads((DOCS / js).read_text()))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare only; exit 1 on a difference")
    ns = ap.parse_args(argv)
    stale = []
    for module, js, md, fn in TABLES:
        text = render(module, js, fn)
        path = DOCS / md
        if ns.check:
            if not path.exists() or path.read_text() != text:
                stale.append(f"docs/{md} (python benchmarks/render_docs.py, from docs/{js})")
        else:
            path.write_text(text)
    for s in stale:
        print(f"[render_docs] differs from its JSON: {s}", file=sys.stderr)
    if ns.check and not stale:
        print(f"[render_docs] {len(TABLES)} tables match their JSON")
    return 1 if stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
