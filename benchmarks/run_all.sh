#!/usr/bin/env bash
# Run the benchmarks whose tables are in docs/, each writing its JSON and the table made from
# it, then check every table against its JSON (benchmarks/render_docs.py --check).
#   benchmarks/run_all.sh [--quick]
# --quick: two spread corners instead of eight, a 6-minute soak instead of the hour, 300
# campaign variants; the real-time ones (visitors, soak) want a machine with nothing else
# running. The whole set without --quick takes a few hours on a 2-core machine.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
quick=()
soak=(--minutes 60); campaign=()
if [[ "${1:-}" == "--quick" ]]; then
  quick=(--quick); soak=(--minutes 6); campaign=(--limit 300)
elif [[ -n "${1:-}" ]]; then
  echo "usage: benchmarks/run_all.sh [--quick]" >&2; exit 2
fi
./scripts/setup.sh
# shellcheck disable=SC1091
source scripts/env.sh
step() { echo "[run_all] $*"; "$@"; }
step python benchmarks/fault_matrix.py
step python benchmarks/bench_actuator.py "${quick[@]}"
step python benchmarks/bench_control.py "${quick[@]}"
step python benchmarks/bench_identify.py "${quick[@]}"
step python benchmarks/bench_campaign.py "${campaign[@]}"
step python benchmarks/cut_out_map.py
step python benchmarks/bench_visitors.py
step python benchmarks/soak.py "${soak[@]}"
step python benchmarks/render_docs.py --check
