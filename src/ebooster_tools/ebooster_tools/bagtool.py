"""Bag utilities (no ROS needed).

python -m ebooster_tools.bagtool info BAG       # topics, types, counts, rates, files
python -m ebooster_tools.bagtool recover BAG    # close the .mcap files of a killed recorder
                                                # (up to the last whole chunk), rewrite
                                                # metadata.yaml
python -m ebooster_tools.bagtool reindex BAG    # rewrite metadata.yaml from the .mcap files
                                                # (e.g. a folder of .mcap files without one)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ebooster_tools import mcapio
from ebooster_tools.bag import BagReader, recover, reindex


def info(path: Path) -> str:
    with BagReader(path) as r:
        lines = [
            f"bag:       {path}",
            f"files:     {', '.join(p.name for p in r.files)}"
            + ("" if r.complete else "  (NOT closed: run `bagtool recover`)"),
            f"duration:  {r.duration:.3f} s   messages: {r.message_count}",
        ]
        for t in sorted(r.topics.values(), key=lambda t: t.name):
            rate = t.count / r.duration if r.duration > 0 else 0.0
            lines.append(f"  {t.name:28s} {t.msgtype:40s} {t.count:9d}  {rate:8.1f} Hz")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("info", "recover", "reindex"))
    ap.add_argument("bag", type=Path)
    ns = ap.parse_args(argv)
    try:
        if ns.command == "info":
            print(info(ns.bag))
        elif ns.command == "recover":
            for line in recover(ns.bag):
                print(line)
        else:
            if not ns.bag.is_dir():
                print(f"{ns.bag}: reindex needs a bag folder", file=sys.stderr)
                return 2
            reindex(ns.bag)
            print(f"{ns.bag / 'metadata.yaml'} written")
    except (FileNotFoundError, mcapio.McapError) as exc:
        print(f"bagtool: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
