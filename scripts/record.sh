#!/usr/bin/env bash
# Record a running graph (any graph on this ROS_DOMAIN_ID) to a rosbag2 MCAP bag, in the
# foreground; Ctrl-C (SIGINT) or SIGTERM closes the bag cleanly.
#   scripts/record.sh [-o BAG] [--compression zstd|lz4|none] [--split-size MB]
#                     [--split-duration S] [TOPIC ...]        (no topic: all topics)
# Default BAG: bags/record-<date>-<time>. After a SIGKILL: python -m ebooster_tools.bagtool
# recover BAG.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
bag="bags/record-$(date +%Y%m%d-%H%M%S)"; comp=zstd; split_mb=0.0; split_s=0.0; topics=()
usage="usage: record.sh [-o BAG] [--compression zstd|lz4|none] [--split-size MB] [--split-duration S] [TOPIC ...]"
while [[ $# -gt 0 ]]; do
  case "$1" in
    -o|--output) bag="${2:?$usage}"; shift 2 ;;
    --compression) comp="${2:?$usage}"; shift 2 ;;
    --split-size) split_mb="${2:?$usage}"; shift 2 ;;
    --split-duration) split_s="${2:?$usage}"; shift 2 ;;
    -h|--help) echo "$usage"; exit 0 ;;
    -*) echo "[record] unknown option $1; $usage" >&2; exit 2 ;;
    *) topics+=("$1"); shift ;;
  esac
done
list=""
for t in "${topics[@]}"; do list+="${list:+,}'$t'"; done
[[ -n "$list" ]] || list="''"
cd "$ROOT"
echo "[record] $bag (${#topics[@]} topic(s) chosen, 0 = all; domain ${ROS_DOMAIN_ID}); Ctrl-C stops"
exec "$ROOT/install/ebooster_tools/lib/ebooster_tools/recorder" --ros-args \
  -p use_sim_time:=true -p "output:=$bag" -p "topics:=[$list]" -p "compression:=$comp" \
  -p "split_size_mb:=$split_mb" -p "split_duration_s:=$split_s"
