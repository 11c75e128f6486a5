"""The parameter tables of the package READMEs, from the dataclasses (unit, range, meaning) and
the params files (value): one markdown table per node, on stdout.

    python scripts/param_tables.py pressure_controller inverse_model

A node's table lists the parameters of every set its package registers for it
(paramspec.NodeParams, which ebooster_common.node_tools.declare_params declares); paste it
over the table in the package README.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import acc_planner  # noqa: F401 - each package registers its nodes' parameters
import ebooster_control  # noqa: F401
import ebooster_plant  # noqa: F401
from ebooster_common import paramspec

ROOT = Path(__file__).resolve().parents[1]


def _classes(node: str) -> tuple[type, ...]:
    try:
        return paramspec.node_params(node).sets()
    except paramspec.ConfigError as exc:
        raise SystemExit(f"param_tables: {exc}") from None


def _value(v: object) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def _range(f: paramspec.FieldSpec) -> str:
    if f.kind in (bool, str) or not (math.isfinite(f.lo) and math.isfinite(f.hi)):
        return "-"
    return f"{f.lo:g} .. {f.hi:g}"


def table(node: str) -> str:
    values = paramspec.read_node_params(ROOT / "config" / f"{node}.yaml", node)
    out = ["| parameter | value | unit | range | meaning |", "|---|---|---|---|---|"]
    for cls in _classes(node):
        for f in paramspec.field_specs(cls):
            v = _value(values[f.name]) if f.name in values else "(set by the scripts)"
            out.append(f"| `{f.name}` | {v} | {f.unit or '-'} | {_range(f)} | {f.description} |")
    return "\n".join(out)


def main(argv: list[str]) -> int:
    for node in argv or ["pressure_controller", "inverse_model"]:
        print(f"`config/{node}.yaml` (node `{node}`):\n\n{table(node)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
