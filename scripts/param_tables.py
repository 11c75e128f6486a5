"""The parameter tables of the package READMEs, from the dataclasses (unit, range, meaning) and
the params files (value): one markdown table per node, on stdout.

    python scripts/param_tables.py pressure_controller inverse_model

A node's table lists the parameters of every set its package registers for it
(paramspec.NodeParams, which ebooster_common.node_tools.declare_params declares); paste it
over the table in the package README. Every parameter is read-only at run time (``ros2 param
set`` is refused with the reason) except the ACC's ``set_speed`` and ``time_gap``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import acc_planner  # noqa: F401 - each package registers its nodes' parameters
import ebooster_control  # noqa: F401
import ebooster_plant  # noqa: F401
import ebooster_tools  # noqa: F401
from ebooster_common import paramspec

ROOT = Path(__file__).resolve().parents[1]


#: The nodes whose parameters come from param specs (tests/test_parameters.py checks them on
#: the running graph against these tables' classes).
NODES = (
    "plant",
    "pressure_controller",
    "inverse_model",
    "acc_planner",
    "emergency_brake",
    "recorder",
)


def classes(node: str) -> list[type]:
    """The parameter classes ``node`` declares (its package's registration)."""
    try:
        return list(paramspec.node_params(node).sets())
    except paramspec.ConfigError as exc:
        raise SystemExit(f"param_tables: {exc}") from None


def _value(v: object) -> str:
    if v == "":
        return "''"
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
    """The node's table: the params file's values (a tool without one: the defaults)."""
    path = ROOT / "config" / f"{node}.yaml"
    values = paramspec.read_node_params(path, node) if path.exists() else {}
    out = ["| parameter | value | unit | range | meaning |", "|---|---|---|---|---|"]
    for cls in classes(node):
        for f in paramspec.field_specs(cls):
            if f.name in values:
                v = _value(values[f.name])
            elif f.default is not paramspec.REQUIRED:
                v = f"{_value(f.default)} (default)"
            else:
                v = "(set by the scripts)"
            out.append(f"| `{f.name}` | {v} | {f.unit or '-'} | {_range(f)} | {f.description} |")
    return "\n".join(out)


def main(argv: list[str]) -> int:
    for node in argv or ["pressure_controller", "inverse_model"]:
        where = (
            f"`config/{node}.yaml`" if (ROOT / "config" / f"{node}.yaml").exists() else "defaults"
        )
        print(f"{where} (node `{node}`):\n\n{table(node)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
