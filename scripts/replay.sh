#!/usr/bin/env bash
# Replay a bag, or re-run a recorded run's commands on the current code (regression workflow).
#   scripts/replay.sh BAG [--rate R] [--clock] [--topics T ...] [--loop] ...
#       publish the bag into the running graph (python -m ebooster_tools.replay --help)
#   scripts/replay.sh --regress BAG [SCENARIO] [NEW_BAG]
#       start the graph on SCENARIO (default: the bag name's prefix before -YYYYmmdd-HHMMSS)
#       without the ACC, emergency brake and scenario commands; feed it BAG's /ebooster/decel_cmd,
#       /ebooster/accel_cmd and /vehicle/drive_cmd at their scenario times; record NEW_BAG
#       (default bags/<scenario>-regress-<date>-<time>), analyse it and compare it with BAG.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
if [[ "${1:-}" != "--regress" ]]; then
  [[ $# -ge 1 ]] || { sed -n '2,10p' "$0" >&2; exit 2; }
  exec python -m ebooster_tools.replay "$@" --ros-args -p use_sim_time:=false
fi
shift
old="${1:?usage: replay.sh --regress BAG [SCENARIO] [NEW_BAG]}"
old="${old%/}"
[[ -d "$old" ]] || { echo "[replay] no bag $old" >&2; exit 2; }
scenario="${2:-$(basename "$old" | sed -E 's/-[0-9]{8}-[0-9]{6}$//')}"
file="$scenario"; [[ -f "$file" ]] || file="config/scenarios/$scenario.yaml"
[[ -f "$file" ]] || { echo "[replay] no scenario '$scenario' (give it as 2nd argument)" >&2; exit 2; }
name="$(basename "$file" .yaml)-regress-$(date +%Y%m%d-%H%M%S)"
new="${3:-bags/$name}"
export EBOOSTER_RUN_DIR="${EBOOSTER_RUN_DIR:-$ROOT/.run/$name}"
mkdir -p "$EBOOSTER_RUN_DIR/logs"
# The same scenario with every command source of the graph off: the replayer is the only one.
python - "$file" "$EBOOSTER_RUN_DIR/scenario.yaml" <<'PY'
import sys, yaml
data = yaml.safe_load(open(sys.argv[1]))
for key in ("acc", "emergency"):
    if isinstance(data.get(key), dict):
        data[key]["enabled"] = False
data.pop("commands", None)
data["name"] = str(data.get("name", "scenario")) + "_regress"
open(sys.argv[2], "w").write(yaml.safe_dump(data, sort_keys=False))
PY
cleanup() {
  local pidf="$EBOOSTER_RUN_DIR/command_replay.pid"
  if [[ -f "$pidf" ]]; then kill "$(cat "$pidf")" 2>/dev/null || true; rm -f "$pidf"; fi
  ./scripts/stop_graph.sh >/dev/null || true
}
trap cleanup EXIT INT TERM
echo "[replay] commands of $old -> scenario $scenario (no ACC) -> $new"
nohup python -m ebooster_tools.replay "$old" --commands-only --quiet > "$EBOOSTER_RUN_DIR/logs/command_replay.log" 2>&1 &
echo $! > "$EBOOSTER_RUN_DIR/command_replay.pid"
./scripts/start_graph.sh "$EBOOSTER_RUN_DIR/scenario.yaml" "$new"
plant_pid="$(cat "$EBOOSTER_RUN_DIR/plant.pid")"
while kill -0 "$plant_pid" 2>/dev/null; do sleep 1; done
cleanup
trap - EXIT INT TERM
python -m ebooster_tools.analyse "$new" --out "reports/$(basename "$new")" --quiet
python -m ebooster_tools.compare "$old" "$new" --out "reports/compare-$(basename "$old")-vs-$(basename "$new")" --quiet
